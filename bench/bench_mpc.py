"""Benchmark of the MPC solve: SLSQP with analytic derivatives vs finite differences.

The problem instances are collected from short seeded closed-loop episodes of four
kinds (the CAV's own Euler dynamics, the MPC re-planned every 1 s and its first two
0.5 s steps applied):

* cruise          free road or a far, steady leader; signal out of range
* red_approach    fixed-time signal 20 s green / 2 s yellow / 20 s red, random offset
* leader_braking  the leader brakes at 2 to 4.5 m/s^2 (to a stop or a lower speed)
* cut_in          a vehicle cuts in 8 to 25 m ahead 2 to 6 s into the horizon

Every instance (input + warm start) is then solved twice in the same run, once with the
analytic gradient and constraint Jacobian and once with ``jac=None`` (SLSQP's own
finite differences), and the solve-time statistics are printed side by side.

Run:  PYTHONPATH=src/ecolc_controller python bench/bench_mpc.py [--episodes 6] [--seed 1]
(the script also finds the package itself when run from the repository root)
"""

from __future__ import annotations

import argparse
import os
import sys
import time

# One BLAS thread, as the controller process should run (set before numpy loads): the
# problem is tiny, and OpenBLAS worker threads spinning on a shared 2-core box cost
# 10x in the tail.  Override with OPENBLAS_NUM_THREADS=... to compare.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(_HERE, "..", "src", "ecolc_controller"))

from ecolc_controller.mpc import EcoMpc  # noqa: E402
from ecolc_controller.mpc_types import MpcInput  # noqa: E402
from ecolc_model.preceding import PrecedingTrajectory  # noqa: E402
from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo  # noqa: E402
from ecolc_controller.mpc_params import MpcParams  # noqa: E402

sys.path.insert(0, _HERE)
from _util import machine, stats, write_section  # noqa: E402

DT = 0.5
STOP_LINE_M = 500.0
LEADER_LENGTH_M = 5.0


def fixed_time_spat(offset_s: float, t_end_s: float = 400.0) -> SpatInfo:
    """20 s green, 2 s yellow, 20 s red (paper, Numerical results)."""
    phases, t = [], -offset_s - 42.0
    while t < t_end_s:
        phases += [PhaseInterval(GREEN, t, t + 20.0), PhaseInterval(YELLOW, t + 20.0, t + 22.0),
                   PhaseInterval(RED, t + 22.0, t + 42.0)]
        t += 42.0
    return SpatInfo(STOP_LINE_M, tuple(phases))


class Leader:
    """Piecewise-constant-acceleration leader: (t_start, accel) segments, v >= 0."""

    def __init__(self, x0, v0, segments, v_cap=15.0):
        self.x0, self.v0, self.seg, self.v_cap = x0, v0, segments, v_cap

    def state(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        grid = np.arange(0.0, t.max() + 0.05, 0.05)
        acc = np.zeros_like(grid)
        for ts, a in self.seg:
            acc[grid >= ts] = a
        v = np.empty_like(grid)
        v[0] = self.v0
        for i in range(1, grid.size):
            v[i] = min(max(v[i - 1] + acc[i - 1] * 0.05, 0.0), self.v_cap)
        x = self.x0 + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.05)))
        return np.interp(t, grid, x), np.interp(t, grid, v)


def trajectory(leader, t0, cut_in=None):
    ts = t0 + DT * np.arange(21)
    x, v = leader.state(ts)
    sig = 0.5 + 0.15 * (ts - t0)
    if cut_in is not None:
        t_lc, other = cut_in
        xc, vc = other.state(ts)
        after = ts >= t_lc
        x, v = np.where(after, xc, x), np.where(after, vc, v)
    return PrecedingTrajectory(ts, x, v, sig, length_m=LEADER_LENGTH_M)


def episode(kind, rng, params, cycles=15):
    """Closed-loop episode; returns the (input, warm start) of every cycle."""
    mpc = EcoMpc(params)
    t, spat, leader, cut = 0.0, None, None, None
    if kind == "cruise":
        x, v = 0.0, rng.uniform(10.0, 15.0)
        if rng.random() < 0.5:
            leader = Leader(x + rng.uniform(40, 90), rng.uniform(12, 15), [])
    elif kind == "red_approach":
        x, v = STOP_LINE_M - rng.uniform(120, 340), rng.uniform(8.0, 15.0)
        spat = fixed_time_spat(rng.uniform(0, 42))
        if rng.random() < 0.4:
            leader = Leader(x + rng.uniform(30, 60), rng.uniform(8, 14), [])
    elif kind == "leader_braking":
        x, v = 0.0, rng.uniform(10.0, 15.0)
        gap = rng.uniform(18.0, 40.0)
        leader = Leader(x + gap + LEADER_LENGTH_M, v, [(rng.uniform(0.5, 3.0),
                                                       -rng.uniform(2.0, 4.5))])
    else:  # cut_in
        x, v = 0.0, rng.uniform(12.0, 15.0)
        leader = Leader(x + rng.uniform(40, 60), 15.0, [])
        t_lc = rng.uniform(2.0, 6.0)
        vc = rng.uniform(10.0, 15.0)
        xa, _ = Leader(x, v, []).state(t_lc)
        other = Leader(0.0, vc, [])
        gap_lc = rng.uniform(8.0, 25.0)
        other.x0 = float(xa[0]) + gap_lc + LEADER_LENGTH_M - vc * t_lc
        cut = (t_lc, other)
    a_last, out = 0.0, []
    for _ in range(cycles):
        traj = None
        if leader is not None:
            traj = trajectory(leader, t, cut)
        inp = MpcInput(t, x, v, a_last, leader=traj, spat=spat)
        out.append((inp, mpc.warm_start(t)))
        res = mpc.solve(inp)
        plan = res.accels_mps2 if np.all(np.isfinite(res.accels_mps2)) else np.full(20, -2.0)
        for k in range(2):
            a = float(np.clip(plan[k], -4.5, 2.6))
            v_new = max(v + a * DT, 0.0)
            x += v * DT
            v, a_last, t = v_new, a, t + DT
        if spat is not None and x > STOP_LINE_M + 50:
            break
    return out


def time_solves(instances, params, gradients):
    """(wall times, CPU times, iterations, number of usable plans) of every instance."""
    mpc = EcoMpc(params, gradients=gradients)
    wall, cpu, iters, ok = [], [], [], 0
    for inp, guess in instances:
        mpc.reset()
        if guess is not None:
            mpc.remember(inp.time_s, guess)
        c0, t0 = time.thread_time(), time.perf_counter()
        res = mpc.solve(inp)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        iters.append(res.iterations)
        ok += int(res.success or res.feasible)
    return np.array(wall), np.array(cpu), np.array(iters), ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6, help="episodes per kind")
    ap.add_argument("--cycles", type=int, default=15, help="re-plans per episode")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    # no wall-time limit here: the finite-difference reference must run to convergence
    params = MpcParams(timeout_s=60.0)
    rng = np.random.default_rng(args.seed)
    kinds = ("cruise", "red_approach", "leader_braking", "cut_in")
    instances, labels = [], []
    for kind in kinds:
        for _ in range(args.episodes):
            ep = episode(kind, rng, params, args.cycles)
            instances += ep
            labels += [kind] * len(ep)
    labels = np.array(labels)
    counts = ", ".join(f"{k} {np.sum(labels == k)}" for k in kinds)
    print(f"MPC benchmark: {len(instances)} instances ({counts}), "
          f"N={params.horizon_steps}, dt={params.dt_s} s, seed {args.seed}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"load average {os.getloadavg()[0]:.2f}")
    t_an, c_an, it_an, ok_an = time_solves(instances, params, "analytic")
    t_fd, c_fd, it_fd, ok_fd = time_solves(instances, params, "fd")
    print("wall time per solve (CPU time of the solving thread in brackets)")
    print(f"{'':20s}{'median ms':>16s}{'p99 ms':>18s}{'max ms':>10s}{'iter mean/max':>15s}"
          f"{'usable':>9s}")
    for name, t, c, it, ok in (("SLSQP analytic", t_an, c_an, it_an, ok_an),
                               ("SLSQP finite-diff", t_fd, c_fd, it_fd, ok_fd)):
        print(f"{name:20s}{1e3 * np.median(t):8.2f} ({1e3 * np.median(c):6.2f})"
              f"{1e3 * np.percentile(t, 99):9.2f} ({1e3 * np.percentile(c, 99):6.2f})"
              f"{1e3 * t.max():10.2f}{it.mean():9.1f}/{it.max():<5d}{ok:>5d}/{len(t)}")
    print(f"ratio fd/analytic: median {np.median(t_fd) / np.median(t_an):.1f}x, "
          f"p99 {np.percentile(t_fd, 99) / np.percentile(t_an, 99):.1f}x")
    print(f"finite-diff solves over the 0.5 s controller time limit: "
          f"{int(np.sum(t_fd > 0.5))}/{len(t_fd)}; analytic: {int(np.sum(t_an > 0.5))}")
    for kind in kinds:
        m = labels == kind
        print(f"  {kind:16s} analytic median {1e3 * np.median(t_an[m]):6.2f} ms "
              f"p99 {1e3 * np.percentile(t_an[m], 99):6.2f} ms | fd median "
              f"{1e3 * np.median(t_fd[m]):7.2f} ms p99 {1e3 * np.percentile(t_fd[m], 99):7.2f} ms")
    p99 = 1e3 * np.percentile(t_an, 99)
    print(f"target p99 <= 20 ms (analytic): {'met' if p99 <= 20.0 else 'NOT met'} ({p99:.2f} ms)")
    res = {"instances": len(instances), "seed": args.seed, "machine": machine(),
           "analytic": {**stats(t_an, c_an), "iterations_mean": float(it_an.mean()), "usable": ok_an},
           "finite_differences": {**stats(t_fd, c_fd), "iterations_mean": float(it_fd.mean()), "usable": ok_fd},
           "per_kind": {kind: {"analytic": stats(t_an[labels == kind]), "finite_differences": stats(t_fd[labels == kind])}
                        for kind in kinds},
           "target_p99_ms": 20.0, "target_met": bool(p99 <= 20.0)}
    write_section("bench_mpc", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
