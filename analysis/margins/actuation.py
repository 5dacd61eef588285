"""How a held command reaches the plant: the engines' first-order lag and the loop's pure delay.

The engines' thrust lags its command, T' = (T_cmd - T) / tau, so the plant input is the
command through 1 / (tau s + 1). The command also waits ``actuator_delay_s`` for the engines and
the measurement is ``sensor_latency_s`` old. Every update reads the same (old) measurement and
every command reaches the plant only through the engines, so in the state of ``latency`` seconds
ago, the one the controller sees, the loops are those of a command delay of the sum: every loop,
the lateral outer loop and its inner attitude loop alike, sees D = actuator delay + latency (each
rounded to dynamics steps, as the kernel flies them). D is in general a fractional number of
control samples, D = (n + f) T: the command of sample k acts over [kT + D, (k+1)T + D), so over a
period the plant sees u_(k-n-1) for f T and then u_(k-n) (the modified z-transform), and the
discrete state carries the last n (+1 when f > 0) commands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete


@dataclass(frozen=True)
class Actuation:
    """The lag and the loop delay between a held command and the plant input."""

    tau_s: float  # the engines' first-order lag (s); 0: none
    delay_steps: int  # the loop delay in dynamics steps (actuator delay + sensor latency)
    dynamics_hz: int

    @property
    def none(self) -> bool:
        """True when the command reaches the plant at once: the paper's loops."""
        return self.tau_s == 0.0 and self.delay_steps == 0

    def split(self, rate_hz: int) -> tuple[int, float]:
        """The delay as (n, f): n whole samples of a loop at ``rate_hz`` and the fraction f in [0, 1)."""
        n, rest = divmod(self.delay_steps * rate_hz, self.dynamics_hz)
        return int(n), rest / self.dynamics_hz


NONE = Actuation(0.0, 0, 1)
"""The paper's loops: the command reaches the plant at once."""


def steps(seconds: float, dynamics_hz: int) -> int:
    """A delay in whole dynamics steps, as the kernel flies it."""
    return int(round(seconds * dynamics_hz))


def run_actuation(p: dict) -> Actuation:
    """The lag and loop delay of a run from its stored columns (absent in an older store: none)."""
    hz = int(p.get("dynamics_hz", 5000))
    delay = steps(p.get("actuator_delay_s", 0.0), hz) + steps(p.get("sensor_latency_s", 0.0), hz)
    return Actuation(float(p.get("actuator_tau_s", 0.0)), delay, hz)


def zoh(Ac: np.ndarray, Bc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^(Ac dt), int_0^dt e^(Ac s) ds Bc): the plant over dt with its input held."""
    if dt == 0.0:
        return np.eye(len(Ac)), np.zeros_like(Bc)
    Ad, Bd, *_ = cont2discrete((Ac, Bc, np.zeros((1, len(Ac))), np.zeros((1, 1))), dt, method="zoh")
    return Ad, Bd


def lagged(Ac: np.ndarray, Bc: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant behind the lag 1 / (tau s + 1): its input becomes a state (the realised input)."""
    if tau_s == 0.0:
        return Ac, Bc
    n = len(Ac)
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n:], A[n, n] = Ac, Bc, -1.0 / tau_s
    B = np.zeros((n + 1, 1))
    B[n, 0] = 1.0 / tau_s
    return A, B


def sampled(Ac: np.ndarray, Bc: np.ndarray, T: float, act: Actuation) -> tuple[np.ndarray, np.ndarray]:
    """x+ = A x + B u of the plant (Ac, Bc) behind ``act``, its command held every T (1 / an integer rate).

    State: the plant's, then the lag's realised input (when tau > 0), then the past commands
    u_(k-1), ..., u_(k-m), m = n + (1 if f > 0), so that a feedback on the plant's states pads
    with zeros. Over a period the plant sees u_(k-n-1) for f T and u_(k-n) for (1 - f) T:
    x+ = Phi x + G0 u_(k-n) + G1 u_(k-n-1), G0 = int_0^((1-f)T) e^(As) ds B,
    G1 = e^(A (1-f) T) int_0^(fT) e^(As) ds B.
    """
    A_c, B_c = lagged(Ac, Bc, act.tau_s)
    n, f = act.split(int(round(1.0 / T)))
    Phi, _ = zoh(A_c, B_c, T)
    Phi_late, G0 = zoh(A_c, B_c, (1.0 - f) * T)
    _, G_early = zoh(A_c, B_c, f * T)
    G1 = Phi_late @ G_early
    nx, m = len(A_c), n + (1 if f > 0.0 else 0)
    A = np.zeros((nx + m, nx + m))
    B = np.zeros((nx + m, 1))
    A[:nx, :nx] = Phi
    if n == 0:
        B[:nx] = G0
    else:
        A[:nx, nx + n - 1:nx + n] = G0  # slot j (from 1) holds u_(k-j)
    if f > 0.0:
        A[:nx, nx + n:nx + n + 1] += G1
    if m > 0:
        B[nx, 0] = 1.0
        A[nx + np.arange(1, m), nx + np.arange(m - 1)] = 1.0
    return A, B


def padded(K: np.ndarray, size: int) -> np.ndarray:
    """A feedback on the plant's states, zero on the lag's and the past commands' states."""
    out = np.zeros((K.shape[0], size))
    out[:, :K.shape[1]] = K
    return out
