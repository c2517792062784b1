"""Is a sweep bit-reproducible on this machine? The same spec swept several times (fresh processes,
the same chunk), optionally with XLA flags, and every rollout's metrics compared to the first run.

A resume is bit-identical only where a straight run is (README, "When a resume is
bit-identical"); this measures whether two straight runs are, and, with ``--variant``, whether an
XLA flag makes them so.

usage: python benchmarks/determinism.py SPEC [--runs 2] [--chunk N] [--out DIR]
           [--variant NAME=XLA_FLAGS ...] [--json OUT]
e.g.   python benchmarks/determinism.py sweeps/minitaur_refined_replicates.toml --size 16 \\
           --variant det=--xla_gpu_exclude_nondeterministic_ops=true
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time

import h5py
import numpy as np


def shrink(spec: str, size: int, out: str) -> str:
    """A copy of ``spec`` with every ``linspace`` axis cut to ``size`` points."""
    text = open(spec).read()
    text = re.sub(r"linspace = \[([^,\]]+),\s*([^,\]]+),\s*\d+\]", lambda m: f"linspace = [{m.group(1)}, {m.group(2)}, {size}]", text)
    with open(out, "w") as f:
        f.write(text)
    return out


def sweep(spec: str, out: str, chunk: int | None, flags: str | None) -> float | None:
    """Sweep ``spec`` into a new file ``out`` (an old one removed: no resume); its wall time, or
    None where the sweep failed (an XLA flag this version does not know)."""
    if os.path.exists(out):
        os.remove(out)
    env = dict(os.environ)
    if flags:
        env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " " + flags).strip()
    cmd = [sys.executable, "-m", "gaitjax.cli", "sweep", spec, "-o", out, "-q", "--overwrite"]
    if chunk:
        cmd += ["--chunk", str(chunk)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    tail = (r.stdout + r.stderr).strip().splitlines()
    print(f"# {' '.join(cmd[1:])} (XLA_FLAGS {flags or '-'}): rc {r.returncode}, {wall:.1f} s; "
          f"{tail[-1] if tail else ''}", flush=True)
    if r.returncode != 0:
        print(f"# failed: {' '.join(tail[-3:])}", flush=True)
        return None
    return wall


def compare(a: str, b: str) -> dict:
    """Per metric over every rollout: how many values differ (NaN = NaN), the largest difference,
    and how many rollouts changed their failed flag."""
    out = {"differing": {}, "max_abs": {}}
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names = json.loads(fa.attrs["metric_names"])
        total = 0
        for m in names:
            x, y = fa[m][()], fb[m][()]
            same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else (x == y)
            out["differing"][m] = int((~same).sum())
            fin = np.isfinite(x) & np.isfinite(y) if x.dtype.kind == "f" else np.ones(x.shape, bool)
            out["max_abs"][m] = float(np.abs(x[fin].astype(float) - y[fin].astype(float)).max()) if fin.any() else 0.0
            total = x.size
        out["rollouts"] = int(total)
        if "failed" in fa:
            out["failed_flips"] = int((fa["failed"][()] != fb["failed"][()]).sum())
    out["identical"] = all(v == 0 for v in out["differing"].values())
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--size", type=int, default=0, help="cut linspace axes to this many points")
    ap.add_argument("--chunk", type=int, default=None)
    ap.add_argument("--out", default="determinism_out")
    ap.add_argument("--variant", action="append", default=[], metavar="NAME=XLA_FLAGS")
    ap.add_argument("--json")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    spec = shrink(a.spec, a.size, os.path.join(a.out, "spec.toml")) if a.size else a.spec
    report = {"spec": a.spec, "size": a.size, "chunk": a.chunk, "variants": {}}
    for name, flags in [("default", None)] + [tuple(v.split("=", 1)) for v in a.variant]:
        files, walls = [], []
        for i in range(a.runs):
            f = os.path.join(a.out, f"{name}_{i}.h5")
            walls.append(sweep(spec, f, a.chunk, flags))
            files.append(f)
            if walls[-1] is None:
                break
        if None in walls:
            report["variants"][name] = dict(flags=flags, failed=True)
            continue
        cmp = [compare(files[0], f) for f in files[1:]]
        report["variants"][name] = dict(flags=flags, walls=walls, against_first=cmp)
        for i, c in enumerate(cmp, 1):
            worst = {k: v for k, v in c["differing"].items() if v}
            print(f"{name}: run {i} against run 0: {'bit-identical' if c['identical'] else 'differs'} "
                  f"({c['rollouts']} rollouts; values differing per metric: {worst or 'none'}; "
                  f"failed flags flipped: {c.get('failed_flips', 0)}; largest cot difference "
                  f"{c['max_abs'].get('cot', 0):.3g})", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
