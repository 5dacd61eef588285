"""The eight fixed throttleable engines: geometry, allocation matrix and its pseudo-inverse.

docs/model.md, "Engines" and "Control allocation": column i of the 4x8 matrix B is
[d_i . b3 ; p_i x d_i], and commanded thrusts are B+ [u1, M1, M2, M3].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_ENGINES = 8


@dataclass(frozen=True)
class EngineSet:
    """Engine positions p_i (m, body frame) and unit force directions d_i, one row per engine."""

    positions: np.ndarray  # (8, 3)
    directions: np.ndarray  # (8, 3)

    def __post_init__(self) -> None:
        for name in ("positions", "directions"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (N_ENGINES, 3):
                raise ValueError(f"engine {name} must be 8 rows of 3 numbers, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"engine {name} must be finite")
            object.__setattr__(self, name, arr)
        norms = np.linalg.norm(self.directions, axis=1)
        if np.any(norms == 0.0):
            raise ValueError("engine directions must be non-zero vectors")
        object.__setattr__(self, "directions", self.directions / norms[:, None])

    @property
    def torque_arms(self) -> np.ndarray:
        """Torque per newton of each engine, p_i x d_i, one row per engine."""
        return np.cross(self.positions, self.directions)

    def allocation_matrix(self) -> np.ndarray:
        """The 4x8 map from engine thrusts to (axial force, roll, pitch, yaw moments)."""
        return np.vstack([self.directions[:, 2], self.torque_arms.T])

    def allocation_pinv(self) -> np.ndarray:
        """Moore-Penrose pseudo-inverse of the allocation matrix (8x4)."""
        return np.linalg.pinv(self.allocation_matrix())


def msl_engines(
    radius_m: float = 1.6, height_m: float = 0.4, spread_deg: float = 10.0, cant_deg: float = 20.0
) -> EngineSet:
    """The `msl` geometry: four pairs at 45 + 90k deg, split by +-spread, canted outward by cant."""
    i = np.arange(N_ENGINES)
    pair_az = np.deg2rad(45.0 + 90.0 * (i // 2))
    engine_az = pair_az + np.where(i % 2 == 0, 1.0, -1.0) * np.deg2rad(spread_deg)
    c = np.deg2rad(cant_deg)
    positions = np.column_stack(
        [radius_m * np.cos(engine_az), radius_m * np.sin(engine_az), np.full(N_ENGINES, height_m)]
    )
    directions = np.column_stack(
        [-np.sin(c) * np.cos(pair_az), -np.sin(c) * np.sin(pair_az), np.full(N_ENGINES, np.cos(c))]
    )
    return EngineSet(positions, directions)


def misaligned(directions: np.ndarray, misalignment_deg: np.ndarray) -> np.ndarray:
    """The flown directions (docs/model.md, "Misalignment"): engine i's d_i turned by eps_i1 about
    body x, then eps_i2 about body y, d_i' = Ry(eps_i2) Rx(eps_i1) d_i (8 x 2 angles in degrees)."""
    out = np.empty_like(directions)
    for i, (a, b) in enumerate(np.deg2rad(np.asarray(misalignment_deg, dtype=float))):
        rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
        ry = np.array([[np.cos(b), 0.0, np.sin(b)], [0.0, 1.0, 0.0], [-np.sin(b), 0.0, np.cos(b)]])
        out[i] = ry @ (rx @ directions[i])
    return out


def flown_geometry(engines: EngineSet, cg_offset_m: np.ndarray,
                   misalignment_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The flown vehicle's force directions and torque per newton about its true centre of mass:
    (p_i - cg_offset) x d_i' with d_i' the misaligned directions. The allocation keeps the nominal
    geometry; at zero offset and misalignment these are the nominal rows, bit for bit."""
    directions = misaligned(engines.directions, misalignment_deg)
    return directions, np.cross(engines.positions - np.asarray(cg_offset_m, dtype=float), directions)


def aware_pinv(engines: EngineSet, out: int) -> np.ndarray:
    """The allocation that knows engine ``out`` has failed (docs/model.md, "Engine-out and allocation"): the
    pseudo-inverse of the seven remaining columns of B, the failed engine's row zero (8 x 4)."""
    keep = [i for i in range(N_ENGINES) if i != out]
    pinv = np.zeros((N_ENGINES, 4))
    pinv[keep] = np.linalg.pinv(engines.allocation_matrix()[:, keep])
    return pinv
