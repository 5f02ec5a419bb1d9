"""The figures of the README's validation table, measured in one run (float64, CPU).

* relaxed twisted rings (ex4 moduli, twist 2 and 5) against the closed form of homework Part 2:
  errors of R_eq, F and the tilt of D³ at n = 25, 50, 100, 200 and the fitted orders;
* an open rod with intrinsic curvature (0, κ, τ) relaxed from straight to its helix: error of the
  end-to-end distance at n = 40, 80, 160 and the fitted order;
* autodiff loads against the hand-written eqs. (84)–(89) (jaxrod/_reference/hand_loads.py) on random rods: the
  largest relative difference, and the net force and torque of a closed rod.

Writes `scripts/results/validation_summary.json`.  Usage: `python scripts/tools/validation_summary.py`.
"""

from __future__ import annotations

import json
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from scipy.stats import linregress  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

import jaxrod  # noqa: E402
from jaxrod import analytic  # noqa: E402
from jaxrod._reference.hand_loads import hand_rod_loads  # noqa: E402
from jaxrod._reference.problems import helix_problem, random_moduli, random_rod  # noqa: E402

R, A, A3, B = 2.5, 0.3, 0.2, 54.0


def order(ns, errs):
    return float(-linregress(np.log(ns), np.log(errs)).slope)


def rings():
    moduli = jaxrod.Moduli(a=(A, A, A3), b=B)
    out = {}
    for tw in (2, 5):
        exact = analytic.twisted_ring(R, A, A3, B, tw)
        ns, errs = [25, 50, 100, 200], {"R_eq": [], "F": [], "tilt": []}
        for n in ns:
            rod = jaxrod.relax(jaxrod.ring(n, R, tw), moduli)
            F, _ = jaxrod.internal_loads(rod, moduli)
            errs["R_eq"].append(abs(float(jnp.mean(jnp.linalg.norm(rod.X[:, :2], axis=1)) - exact.R_eq)))
            errs["F"].append(abs(float(jnp.mean(F[:, 2]) - exact.F_axial)))
            errs["tilt"].append(abs(float(jnp.mean(-jnp.arcsin(rod.D[:, 2, 2])) - exact.tilt)))
        out[f"twist_{tw}"] = {
            "n": ns,
            "errors": errs,
            "relative_error_n200": {
                "R_eq": errs["R_eq"][-1] / float(exact.R_eq),
                "F": errs["F"][-1] / float(exact.F),
                "tilt": errs["tilt"][-1] / float(exact.tilt),
            },
            "orders": {k: order(ns, v) for k, v in errs.items()},
        }
        print(f"ring twist {tw}: orders {out[f'twist_{tw}']['orders']}")
    return out


def helix():
    L, moduli, chord = helix_problem()
    ns, errs = [40, 80, 160], []
    for n in ns:
        rod = jaxrod.relax(jaxrod.straight(n, L), moduli, max_steps=200)
        errs.append(abs(float(jnp.linalg.norm(rod.X[-1] - rod.X[0])) - chord))
    print(f"helix: errors {errs}, order {order(ns, errs):.3f}")
    return {"n": ns, "errors": errs, "order": order(ns, errs)}


def loads():
    worst, net = 0.0, 0.0
    for seed in range(6):
        k1, k2 = jax.random.split(jax.random.PRNGKey(seed))
        closed = seed % 2 == 0
        rod = random_rod(k1, 64, closed=closed)
        mod = random_moduli(k2, kappa=seed % 3 == 0)
        f, n = jaxrod.rod_loads(rod, mod)
        fh, nh = hand_rod_loads(rod, mod)
        worst = max(worst, float(jnp.max(jnp.abs(f - fh)) / jnp.max(jnp.abs(fh))))
        worst = max(worst, float(jnp.max(jnp.abs(n - nh)) / jnp.max(jnp.abs(nh))))
        if closed:
            ds = rod.ds
            Ft = jnp.sum(f, 0) * ds
            Tt = jnp.sum(n + jnp.cross(rod.X, f), 0) * ds
            scale_f = jnp.sum(jnp.abs(f)) * ds
            scale_t = jnp.sum(jnp.abs(n) + jnp.abs(jnp.cross(rod.X, f))) * ds
            net = max(net, float(jnp.max(jnp.abs(Ft)) / scale_f), float(jnp.max(jnp.abs(Tt)) / scale_t))
    print(f"loads: max rel. diff autodiff vs eqs. (84)-(89) {worst:.2e}; net force/torque {net:.2e}")
    return {"max_relative_difference": worst, "net_force_torque_relative": net}


def main():
    res = {"rings": rings(), "helix": helix(), "loads": loads(), "jax": jax.__version__}
    path = ROOT / "scripts" / "results" / "validation_summary.json"
    path.write_text(json.dumps(res, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
