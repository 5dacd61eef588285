"""Stage 3: run the expanded runs in parallel and stream their rows to the store."""
