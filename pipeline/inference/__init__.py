"""The statistics that the pipeline's stages and its analysis both need: intervals and bounds,
the sequential claim design, and what a run's requirements say of it. Below both, so that a
stage (a [stopping] study deciding when to stop) never imports the analysis that reads its store.
"""
