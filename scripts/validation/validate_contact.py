"""Contact keeps rods from passing through each other: the 10-turn ring of tests/loads/test_stress.py and a
Hopf link of two twisted rings, each with and without `jaxrod.Contact`, in Stokes (n = 16, L = 10).

For every saved frame: the linking numbers (the ring's own Lk = Tw + Wr, and the two rings' mutual
linking number, both exact for polygons, `jaxrod.topology`), the writhe, the smallest distance between
non-neighbouring points, the largest rotation angle between neighbouring triads, and the energy.

    python scripts/validation/validate_contact.py            # ~10 min on 2 CPUs
    python scripts/validation/validate_contact.py --quick    # shorter runs

Writes scripts/results/validate_contact.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)


from jaxrod._reference.contact import (  # noqa: E402
    DISTANCE,
    STIFFNESS,
    hopf_scene,
    hopf_series,
    ring_series,
    run,
    self_contact_scene,
)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="t = 20 instead of 60 (ring) and 50 (link)")
    args = p.parse_args()
    t_ring, t_link = (20.0, 20.0) if args.quick else (60.0, 50.0)
    results = {
        "command": "python scripts/validation/validate_contact.py" + (" --quick" if args.quick else ""),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "contact": {"distance": DISTANCE, "stiffness": STIFFNESS},
        "cases": {},
    }
    ring48, ring144 = (lambda tr: ring_series(tr, 5)), (lambda tr: ring_series(tr, 15))
    for name, make, t1, series in (
        ("ring 48 nodes, contact", lambda: self_contact_scene(48, True), t_ring, ring48),
        ("ring 144 nodes, contact", lambda: self_contact_scene(144, True), t_ring, ring144),
        ("ring 144 nodes, no contact", lambda: self_contact_scene(144, False), t_ring, ring144),
        ("Hopf link, contact", lambda: hopf_scene(contact=True), t_link, hopf_series),
        ("Hopf link, no contact", lambda: hopf_scene(contact=False), t_link, hopf_series),
    ):
        start = time.perf_counter()
        tr = run(make(), t1)
        s = series(tr)
        s["seconds"] = time.perf_counter() - start
        results["cases"][name] = s
        last = {k: v[-1] for k, v in s.items() if isinstance(v, list)}
        print(f"{name}: {s['seconds']:.0f} s; last frame {last}", flush=True)
    out = Path(__file__).resolve().parents[1] / "results" / "validate_contact.json"
    out.write_text(json.dumps(results, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
