"""Simulator speed as ratios to a floor this process runs, and step-size accuracy. Run by hand:

    python benchmarks/bench_sim.py

The floor is a bare straight-line scalar RK4 of the same 13-state rigid body
(plain floats, 1/m and 1/J precomputed, the inputs held), with the step count of
a 100 s run at 5000 Hz: what one run would cost if it did nothing but integrate.
Printed: the floor; one whole run (control, allocation, noise, trajectory,
metrics) flown alone and per run in a full batch of W, each as a ratio to the
floor (targets: <= 1.3 alone, issue 8); the same with every option of the
campaign on (issue 21: centre-of-mass offset, thrust scale, misalignment, an
engine-out with the aware allocation, lag, delay, fuel depletion, sensor biases
and latency, initial errors, wind, gusts and drag); compile and
cached start of a fresh process; and how the MSE moves with the dynamics rate.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time

from numba import njit

from pipeline.sim import RunParams, simulate
from pipeline.sim.lanes import W
from pipeline.sim.flight import simulate_batch

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
TARGET_ALONE = 1.3
CAMPAIGN_ON = dict(  # every option of the campaign on (docs/model.md, "Campaign dispersions")
    cg_offset_m=(0.02, -0.01, 0.01), thrust_scale=(0.98, 1.02, 1.0, 0.99, 1.01, 1.0, 0.98, 1.02),
    misalignment_deg=((0.25, -0.25),) * 8, engine_out=3, engine_out_s=40.0, allocation="aware",
    actuator_tau_s=0.05, actuator_delay_s=0.05, fuel_depletion=True,
    position_bias_m=(0.05, -0.05, 0.0), velocity_bias_m_s=(0.01, 0.0, 0.0), angle_bias_rad=(0.002, -0.002, 0.0),
    rate_bias_rad_s=(0.0005, 0.0, 0.0), sensor_latency_s=0.03, position_error_m=(0.5, -0.5, 0.2),
    attitude_error_deg=(1.0, -1.0, 0.5), wind_m_s=(5.0, 2.0, 0.0), gust_sigma_m_s=2.0)
FIRST_RUN = ("import time; t = time.perf_counter(); from pipeline.sim import RunParams, simulate; "
             "simulate(RunParams(duration_s=1.0)); print(time.perf_counter() - t)")


@njit  # numba's default error model: here it gives the faster loop of the two
def floor_rk4(n, dt, m, jxx, jyy, jzz, g, fx, fy, fz, tx, ty, tz):  # straight-line on purpose
    """n RK4 steps of the rigid body under a held body force and torque; returns a checksum."""
    x = y = vx = vy = vz = qx = qy = qz = p = q = r = 0.0
    z, qw = 20.0, 1.0
    im=1.0/m; ijx=1.0/jxx; ijy=1.0/jyy; ijz=1.0/jzz
    for k in range(n):
        ax1 = ((1-2*(qy*qy+qz*qz))*fx + 2*(qx*qy-qw*qz)*fy + 2*(qx*qz+qw*qy)*fz)*im
        ay1 = (2*(qx*qy+qw*qz)*fx + (1-2*(qx*qx+qz*qz))*fy + 2*(qy*qz-qw*qx)*fz)*im
        az1 = (2*(qx*qz-qw*qy)*fx + 2*(qy*qz+qw*qx)*fy + (1-2*(qx*qx+qy*qy))*fz)*im - g
        dqw1 = -0.5*(qx*p+qy*q+qz*r); dqx1 = 0.5*(qw*p+qy*r-qz*q); dqy1 = 0.5*(qw*q+qz*p-qx*r); dqz1 = 0.5*(qw*r+qx*q-qy*p)
        dp1 = (tx-(jzz-jyy)*q*r)*ijx; dq1 = (ty-(jxx-jzz)*r*p)*ijy; dr1 = (tz-(jyy-jxx)*p*q)*ijz
        h = 0.5*dt
        vx2=vx+h*ax1; vy2=vy+h*ay1; vz2=vz+h*az1
        qw2=qw+h*dqw1; qx2=qx+h*dqx1; qy2=qy+h*dqy1; qz2=qz+h*dqz1
        p2=p+h*dp1; q2=q+h*dq1; r2=r+h*dr1
        ax2 = ((1-2*(qy2*qy2+qz2*qz2))*fx + 2*(qx2*qy2-qw2*qz2)*fy + 2*(qx2*qz2+qw2*qy2)*fz)*im
        ay2 = (2*(qx2*qy2+qw2*qz2)*fx + (1-2*(qx2*qx2+qz2*qz2))*fy + 2*(qy2*qz2-qw2*qx2)*fz)*im
        az2 = (2*(qx2*qz2-qw2*qy2)*fx + 2*(qy2*qz2+qw2*qx2)*fy + (1-2*(qx2*qx2+qy2*qy2))*fz)*im - g
        dqw2 = -0.5*(qx2*p2+qy2*q2+qz2*r2); dqx2 = 0.5*(qw2*p2+qy2*r2-qz2*q2); dqy2 = 0.5*(qw2*q2+qz2*p2-qx2*r2); dqz2 = 0.5*(qw2*r2+qx2*q2-qy2*p2)
        dp2 = (tx-(jzz-jyy)*q2*r2)*ijx; dq2 = (ty-(jxx-jzz)*r2*p2)*ijy; dr2 = (tz-(jyy-jxx)*p2*q2)*ijz
        vx3=vx+h*ax2; vy3=vy+h*ay2; vz3=vz+h*az2
        qw3=qw+h*dqw2; qx3=qx+h*dqx2; qy3=qy+h*dqy2; qz3=qz+h*dqz2
        p3=p+h*dp2; q3=q+h*dq2; r3=r+h*dr2
        ax3 = ((1-2*(qy3*qy3+qz3*qz3))*fx + 2*(qx3*qy3-qw3*qz3)*fy + 2*(qx3*qz3+qw3*qy3)*fz)*im
        ay3 = (2*(qx3*qy3+qw3*qz3)*fx + (1-2*(qx3*qx3+qz3*qz3))*fy + 2*(qy3*qz3-qw3*qx3)*fz)*im
        az3 = (2*(qx3*qz3-qw3*qy3)*fx + 2*(qy3*qz3+qw3*qx3)*fy + (1-2*(qx3*qx3+qy3*qy3))*fz)*im - g
        dqw3 = -0.5*(qx3*p3+qy3*q3+qz3*r3); dqx3 = 0.5*(qw3*p3+qy3*r3-qz3*q3); dqy3 = 0.5*(qw3*q3+qz3*p3-qx3*r3); dqz3 = 0.5*(qw3*r3+qx3*q3-qy3*p3)
        dp3 = (tx-(jzz-jyy)*q3*r3)*ijx; dq3 = (ty-(jxx-jzz)*r3*p3)*ijy; dr3 = (tz-(jyy-jxx)*p3*q3)*ijz
        vx4=vx+dt*ax3; vy4=vy+dt*ay3; vz4=vz+dt*az3
        qw4=qw+dt*dqw3; qx4=qx+dt*dqx3; qy4=qy+dt*dqy3; qz4=qz+dt*dqz3
        p4=p+dt*dp3; q4=q+dt*dq3; r4=r+dt*dr3
        ax4 = ((1-2*(qy4*qy4+qz4*qz4))*fx + 2*(qx4*qy4-qw4*qz4)*fy + 2*(qx4*qz4+qw4*qy4)*fz)*im
        ay4 = (2*(qx4*qy4+qw4*qz4)*fx + (1-2*(qx4*qx4+qz4*qz4))*fy + 2*(qy4*qz4-qw4*qx4)*fz)*im
        az4 = (2*(qx4*qz4-qw4*qy4)*fx + 2*(qy4*qz4+qw4*qx4)*fy + (1-2*(qx4*qx4+qy4*qy4))*fz)*im - g
        dqw4 = -0.5*(qx4*p4+qy4*q4+qz4*r4); dqx4 = 0.5*(qw4*p4+qy4*r4-qz4*q4); dqy4 = 0.5*(qw4*q4+qz4*p4-qx4*r4); dqz4 = 0.5*(qw4*r4+qx4*q4-qy4*p4)
        dp4 = (tx-(jzz-jyy)*q4*r4)*ijx; dq4 = (ty-(jxx-jzz)*r4*p4)*ijy; dr4 = (tz-(jyy-jxx)*p4*q4)*ijz
        s = dt/6.0
        x += s*(vx + 2*vx2 + 2*vx3 + vx4); y += s*(vy+2*vy2+2*vy3+vy4); z += s*(vz+2*vz2+2*vz3+vz4)
        vx += s*(ax1+2*ax2+2*ax3+ax4); vy += s*(ay1+2*ay2+2*ay3+ay4); vz += s*(az1+2*az2+2*az3+az4)
        qw += s*(dqw1+2*dqw2+2*dqw3+dqw4); qx += s*(dqx1+2*dqx2+2*dqx3+dqx4); qy += s*(dqy1+2*dqy2+2*dqy3+dqy4); qz += s*(dqz1+2*dqz2+2*dqz3+dqz4)
        p += s*(dp1+2*dp2+2*dp3+dp4); q += s*(dq1+2*dq2+2*dq3+dq4); r += s*(dr1+2*dr2+2*dr3+dr4)
        nrm = math.sqrt(qw*qw+qx*qx+qy*qy+qz*qz)
        inv = 1.0/nrm; qw*=inv; qx*=inv; qy*=inv; qz*=inv
    return x+y+z+vx+vy+vz+qw+qx+qy+qz+p+q+r



FLOOR_ARGS = (2000.0, 1500.0, 1500.0, 2250.0, 3.711, 10.0, -5.0, 7867.0, 1.0, -2.0, 0.5)


def floor_seconds(steps: int, dt: float, repeats: int = 7) -> float:
    """Fastest time of the floor loop over ``steps`` steps (bench_pipeline.py's floor)."""
    floor_rk4(10, dt, *FLOOR_ARGS)
    return best(lambda: floor_rk4(steps, dt, *FLOOR_ARGS), repeats)


def interleaved(calls: list, repeats: int) -> list[float]:
    """The fastest wall time of each call, the calls taken in turn ``repeats`` times, so that a
    passing load on the machine weighs on all of them alike."""
    times = [[] for _ in calls]
    for _ in range(repeats):
        for i, call in enumerate(calls):
            t = time.perf_counter()
            call()
            times[i].append(time.perf_counter() - t)
    return [min(t) for t in times]


def best(call, repeats: int) -> float:
    """Fastest wall time of ``call()`` out of ``repeats``."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        call()
        times.append(time.perf_counter() - t)
    return min(times)


def fresh_process_seconds(cache_dir: str) -> float:
    """Import + first run in a new interpreter whose compiled cache lives under ``cache_dir``."""
    env = dict(os.environ, LANDER_MC_CACHE=cache_dir)
    out = subprocess.run([sys.executable, "-c", FIRST_RUN], env=env, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip())


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process_seconds(cache)
        warm = fresh_process_seconds(cache)
    print(f"fresh process, import + first run: cold cache {cold:.1f} s (compile), cached {warm:.2f} s")

    floor_rk4(10, 2e-4, *FLOOR_ARGS)
    print("\nfloor: bare straight-line RK4, 500,000 steps, timed in turn with each line (best of 7)")
    print(f"{'controller':20} {'noise':>6} {'floor s':>8} {'alone s':>8} {'ratio':>6} {'batch s/run':>12} "
          f"{'ratio':>6}   target alone <= {TARGET_ALONE}")
    for controller in CONTROLLERS:
        for snr in (math.inf, 60.0):
            runs = [RunParams(controller=controller, sensor_snr_db=snr, thruster_snr_db=snr, seed=s)
                    for s in range(W)]
            simulate(runs[0])
            floor, alone, batch = interleaved([lambda: floor_rk4(500_000, 2e-4, *FLOOR_ARGS),
                                               lambda: simulate(runs[0]), lambda: simulate_batch(runs)], 7)
            batch /= W
            flag = "" if alone / floor <= TARGET_ALONE else "  OVER TARGET"
            print(f"{controller:20} {'on' if snr < math.inf else 'off':>6} {floor:8.4f} {alone:8.4f} "
                  f"{alone / floor:6.2f} {batch:12.4f} {batch / floor:6.2f}{flag}")

    print("\nevery campaign option on (issue 21: cg offset, thrust scale, misalignment, engine-out aware, lag, delay,"
          " fuel, biases, latency, initial errors, wind, gusts, drag)")
    for controller in CONTROLLERS:
        runs = [RunParams(controller=controller, sensor_snr_db=60.0, thruster_snr_db=60.0, seed=s, **CAMPAIGN_ON)
                for s in range(W)]
        simulate(runs[0])
        floor, alone, batch = interleaved([lambda: floor_rk4(500_000, 2e-4, *FLOOR_ARGS),
                                           lambda: simulate(runs[0]), lambda: simulate_batch(runs)], 7)
        batch /= W
        print(f"{controller:20} {'on':>6} {floor:8.4f} {alone:8.4f} {alone / floor:6.2f} {batch:12.4f} "
              f"{batch / floor:6.2f}   ({simulate(runs[0]).status})")

    print("\nMSE against dynamics rate (noise-free circle); relative change from 5000 Hz")
    for controller in CONTROLLERS:
        ref = simulate(RunParams(controller=controller)).metrics
        for hz in (5000, 2000, 1000, 500):
            m = simulate(RunParams(controller=controller, dynamics_hz=hz)).metrics
            rel = "  ".join(f"{k} {m[k]:.5g} ({(m[k] - ref[k]) / ref[k]:+.1e})"
                            for k in ("mse_x", "mse_y", "mse_z"))
            print(f"{controller:20} {hz:>5} Hz  {rel}")


if __name__ == "__main__":
    main()
