"""Print the measured certify figures from the folders experiments/certify_measure.sh writes (outputs/)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

OUT = Path("outputs")


def est(name):
    p = OUT / name / "estimate.json"
    return json.loads(p.read_text()) if p.is_file() else None


def wall(name):
    p = OUT / f"{name}.log"
    if not p.is_file():
        return None
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", p.read_text())
    if not m:
        return None
    parts = [float(x) for x in m.group(1).split(":")]
    return sum(v * 60 ** i for i, v in enumerate(reversed(parts)))


def line(name, e):
    x = e["estimate"]
    w = wall(name)
    return (f"{name}: {e['event']}: P = {x['probability']:.4g} (c.o.v. {x['cov']:.3f}, Au & Beck part "
            f"{x.get('cov_au_beck') or float('nan'):.3f}; 95 % [{x['lower']:.4g}, {x['upper']:.4g}]), "
            f"{e['flights']} flights, {e['levels']} levels, {e['failed_flights']} failed"
            + (f", wall {w / 60:.1f} min" if w else ""))


for name in ("certify_straight", "bf_mc", "bf_ss", "reach", "speed", "mission"):
    e = est(name)
    if e is None:
        print(f"{name}: not run")
        continue
    if e.get("estimate") is None or e["status"] != "reached":
        print(f"{name}: {e['status']}: {e.get('statement', '')}, {e['flights']} flights, {e['levels']} levels")
    else:
        print(line(name, e))
    if name == "certify_straight":
        lv = json.loads((OUT / name / "levels.json").read_text())["levels"]
        print("  level thresholds (x where P ~ 10^-j): " +
              ", ".join(f"1e-{l['level']}: {l['threshold_metric']:.3f} m" for l in lv if l["threshold_metric"]))
    if name == "reach" and e.get("variance_reduction_per_flight"):
        print(f"  plain Monte Carlo needs {e['monte_carlo_flights_for_same_cov']:.3g} flights for this c.o.v.: "
              f"variance reduction per flight {e['variance_reduction_per_flight']:.0f}x")

mc, ss = est("bf_mc"), est("bf_ss")
if mc and ss and mc.get("estimate") and ss.get("estimate"):
    a, b = mc["estimate"], ss["estimate"]
    sa, sb = a["probability"] * a["cov"], b["probability"] * b["cov"]
    lin = abs(a["probability"] - b["probability"]) / math.hypot(sa, sb)
    la, lb = math.sqrt(math.log1p(a["cov"] ** 2)), math.sqrt(math.log1p(b["cov"] ** 2))
    lg = abs(math.log(a["probability"] / b["probability"])) / math.hypot(la, lb)
    print(f"brute force vs subset: |P_mc - P_ss| = {lin:.2f} combined standard deviations (linear), "
          f"{lg:.2f} (log); inside the combined 95 % interval: {lin <= 1.96 and lg <= 1.96}")
b = OUT / "bench_certify.json"
if b.is_file():
    for r in json.loads(b.read_text()):
        if r["name"].startswith("certify"):
            vs_z = r.get("overhead_vs_z_flights_fraction", r["overhead_fraction"])  # older files: one figure
            print(f"{r['name']}: {r['flights']} flights, overhead over bare flights {100 * r['overhead_fraction']:.1f} % "
                  f"wall, over the z flights' own time {100 * vs_z:.1f} % ({100 * r['overhead_cpu_fraction']:.1f} % "
                  f"CPU), speed-up {r['speedup']:.2f} on 2 workers, "
                  f"{r['bytes_per_flight'] / 1e3:.0f} kB of z shipped per flight")
