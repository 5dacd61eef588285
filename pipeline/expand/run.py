"""One seeded run of a study, as the workers receive it (kept free of the spec's heavy imports)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pipeline.sim.params import RunParams


@dataclass(frozen=True)
class Run:
    """One seeded run of a study, ready to simulate."""

    run_id: str
    case_id: str
    case: dict[str, Any]  # the swept values of its case
    replicate: int
    params: RunParams | None  # None when no valid dispersion draw was found
    problem: str  # why params is None
    keep_trace: bool
    random: bool  # False: its case has no dispersion and no noise, so it is run once
    level: int | None = None  # the step of an adaptive design (a subset level, a search generation)
    base: RunParams | None = None  # with params None: its case's parameters, and
    drawn: dict[str, Any] | None = None  # the values drawn (None where unknown), so that a refused run
    # is stored with its case (pipeline/store/row.py makes their columns)

    @property
    def snr_db(self) -> float:
        """The common SNR of sensors and thrusters, NaN when they differ."""
        p = self.params
        if p is not None:
            sensor, thruster = p.sensor_snr_db, p.thruster_snr_db
        elif self.base is not None:
            drawn = self.drawn or {}
            sensor = drawn.get("sensor_snr_db", self.base.sensor_snr_db)
            thruster = drawn.get("thruster_snr_db", self.base.thruster_snr_db)
        else:
            sensor = thruster = None
        return sensor if sensor is not None and sensor == thruster else math.nan
