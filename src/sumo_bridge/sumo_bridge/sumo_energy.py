"""Energy of a driven profile from SUMO's own emission models (not our road-load formula).

SUMO's battery device with ``Energy/unknown`` is our road load again (1.11x, the
propulsion efficiency); these models have their own published parameters and physics:

* ``mmpevem``: MMPEVEM (RWTH Aachen MMP's electric-vehicle model: transmission, motor
  loss map, auxiliaries, battery resistance, recuperation limits) with SUMO's shipped
  VW ID.3 parameters (``data/emissions/MMPEVEM/VW_ID3.xml``: 1794 kg, C_D 0.267, ...).
  Net battery energy [J]: recuperation counts negative.  It has no motor-map point at
  standstill and returns NaN there (speed about 0): such samples count 0 and their
  number is reported as ``energy_mmpevem_J_nan_samples``.
* ``hbefa4_petrol``: HBEFA 4.2 fit for a Euro 6ab petrol car
  (``HBEFA4/PC_petrol_Euro-6ab``), fuel [g]; a sensitivity with an engine that idles
  and cannot recuperate.

Both are evaluated by SUMO's ``emissionsDrivingCycle`` on the (time, speed,
acceleration) samples, so the vehicle in the simulation keeps its own type.  Each
sample's rate is held over its interval and weighted (the share of the step inside
the evaluated segment), as the road-load energy is.
"""
from __future__ import annotations

import csv
import math
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Sequence

__all__ = ["SumoEnergyModel", "MODELS", "cycle_totals"]

J_PER_WH = 3600.0
G_PER_MG = 1e-3


@dataclass(frozen=True)
class SumoEnergyModel:
    """One SUMO emission model: how to call it and which output column to integrate."""

    key: str                 # summary name stem
    emission_class: str      # -e (empty: taken from the vType file)
    vtype_file: str = ""     # relative to SUMO_HOME/data/emissions
    vtype: str = ""
    column: str = "electricity"  # Wh/s (electricity) or mg/s (fuel), rates per second
    unit: str = "J"


MODELS = (
    SumoEnergyModel("energy_mmpevem_J", "", "MMPEVEM/VW_ID3.xml", "VW_ID3", "electricity", "J"),
    SumoEnergyModel("fuel_hbefa4_petrol_g", "HBEFA4/PC_petrol_Euro-6ab", column="fuel", unit="g"),
)


def _sumo_home() -> Optional[Path]:
    import os

    if os.environ.get("SUMO_HOME"):
        return Path(os.environ["SUMO_HOME"])
    try:
        import sumo  # eclipse-sumo wheel

        return Path(sumo.SUMO_HOME)
    except ImportError:
        return None


def _start_cycle(model: SumoEnergyModel, timeline: Path, workdir: Path) -> tuple:
    """Start ``emissionsDrivingCycle`` for ``model`` on the samples in ``timeline``;
    returns (process, output file)."""
    from .run_files import find_sumo_binary

    out = workdir / f"cycle-{model.key}.csv"
    cmd = [find_sumo_binary("emissionsDrivingCycle"), "-t", str(timeline), "-o", str(out),
           "--output.attributes", f"time,speed,{model.column}_abs"]
    if model.vtype_file:
        home = _sumo_home()
        if home is None:
            raise RuntimeError("SUMO_HOME unknown: cannot find the MMPEVEM vehicle file")
        cmd += ["--additional-files", str(home / "data" / "emissions" / model.vtype_file),
                "--vtype", model.vtype]
    else:
        cmd += ["-e", model.emission_class]
    # its messages go to a file: two processes writing into pipes read one after the
    # other could block each other
    with open(workdir / f"cycle-{model.key}.log", "wb") as log:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT), out


def _finish_cycle(proc: subprocess.Popen, out: Path, timeout_s: float = 60.0) -> list:
    """Wait for a cycle started by :func:`_start_cycle`; its per-sample rates."""
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, proc.args,
                                            output=out.with_suffix(".log").read_bytes()[-2000:])
    with open(out) as f:
        rows = [r for r in csv.reader(f, delimiter=";") if r]
    return [float(r[2]) for r in rows]


def cycle_totals(times_s: Sequence[float], speeds_mps: Sequence[float],
                 accels_mps2: Sequence[float], dt_s: Sequence[float],
                 weights: Optional[Sequence[float]] = None,
                 models: Sequence[SumoEnergyModel] = MODELS) -> Dict[str, Optional[float]]:
    """``{model.key: total}`` for a sampled profile (None for a model that failed).

    Sample ``k`` (speed, acceleration) holds over ``dt_s[k]`` with weight ``weights[k]``
    (default 1).  Electricity totals are in J, fuel in g.
    """
    n = len(times_s)
    w = [1.0] * n if weights is None else list(weights)
    out: Dict[str, Optional[float]] = {}
    if n == 0:
        return {m.key: 0.0 for m in models}
    errors = (OSError, RuntimeError, ValueError, IndexError, subprocess.SubprocessError)
    with tempfile.TemporaryDirectory(prefix="ecolc_cycle_") as tmp:
        timeline = Path(tmp) / "timeline.csv"
        with open(timeline, "w") as f:
            for t, v, a in zip(times_s, speeds_mps, accels_mps2):
                f.write(f"{t:.3f};{max(v, 0.0):.6f};{a:.6f}\n")
        # the models' processes run at the same time (each reads the same samples)
        started = {}
        for m in models:
            try:
                started[m.key] = _start_cycle(m, timeline, Path(tmp))
            except errors as exc:
                started[m.key] = exc
        for m in models:
            try:
                if isinstance(started[m.key], Exception):
                    raise started[m.key]
                rates = _finish_cycle(*started[m.key])
            except errors as exc:
                out[m.key] = None
                out[m.key + "_error"] = f"{type(exc).__name__}: {exc}"
                continue
            if len(rates) != n:
                out[m.key] = None
                out[m.key + "_error"] = f"{len(rates)} rates for {n} samples"
                continue
            # MMPEVEM has no motor-map point at (near) standstill and returns NaN there:
            # counted as 0 (the car stands or creeps) and reported
            bad = [k for k, r in enumerate(rates) if not math.isfinite(r)]
            out[m.key + "_nan_samples"] = len(bad)
            rates = [0.0 if not math.isfinite(r) else r for r in rates]
            scale = J_PER_WH if m.column == "electricity" else G_PER_MG
            out[m.key] = float(sum(r * d * wk for r, d, wk in zip(rates, dt_s, w)) * scale)
    return out
