"""`jaxrod.output.plot` (twist angle, tube pictures) and the `jaxrod.frontends.ring_demo` entry point."""

import json
import math
import re

import numpy as np
import pytest

import jaxrod
from jaxrod.output.plot import plot_rod, twist_angle


@pytest.mark.parametrize("n, Tw", [(24, 2), (100, 3), (301, -5)])
def test_twist_angle_ring(n, Tw):
    # jaxrod.ring puts D³ along the tangent t_k and D¹ = cos ψ_k r_k + sin ψ_k (t_k × r_k) with
    # ψ_k = 2π Tw k/n. The tangents of a planar circle are carried into each other by rotations
    # about e_z through 2π/n, and that same minimal rotation takes r_k exactly onto r_{k+1}: the
    # transported reference is the radial direction (no holonomy), so φ_k = ψ_k in exact
    # arithmetic. Each increment is one atan2 of O(1) dot products (error ~ a few ulp, ≲ 1e-15),
    # and the cumulative sum over ≤ 300 links stays ≲ 1e-12, well inside 1e-10.
    phi = twist_angle(jaxrod.ring(n, 2.5, Tw))
    assert phi.shape == (n,)
    assert phi[0] == 0.0
    assert abs(phi[-1] - 2 * np.pi * Tw * (n - 1) / n) < 1e-10
    np.testing.assert_allclose(phi, 2 * np.pi * Tw * np.arange(n) / n, rtol=0, atol=1e-10)


@pytest.mark.parametrize("n, t", [(10, 0.7), (64, -3.25)])
def test_twist_angle_straight(n, t):
    # D³ = e_z everywhere, so transport is the identity and φ_k = ψ_k − ψ_0 = 2π t k/n.
    phi = twist_angle(jaxrod.straight(n, 3.0, twist=t))
    assert abs(phi[-1] - 2 * np.pi * t * (n - 1) / n) < 1e-10


def test_twist_angle_rejects_batch():
    rod = jaxrod.ring(8, 1.0, 1)
    import jax

    batched = jax.tree.map(lambda x: np.stack([x, x]), rod)
    with pytest.raises(ValueError, match="single rod"):
        twist_angle(batched)


@pytest.mark.parametrize(
    "rod",
    [jaxrod.ring(40, 2.5, 2, perturbation=(2, 0.2)), jaxrod.helix(60, 1.0, 2.0, 12.0)],
    ids=["closed-ring", "open-helix"],
)
def test_plot_rod_writes_png(tmp_path, rod):
    path = tmp_path / "rod.png"
    fig = plot_rod(rod, path, title="test")
    assert path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig.axes[0].get_title() == "test"
    assert len(fig.axes) == 2  # the 3D axes and the colorbar
    assert fig.axes[1].get_ylabel() == "twist angle of D¹ (rad)"


@pytest.mark.slow  # about 40 s; run with the slow studies
def test_demo_small(tmp_path, capsys):
    from jaxrod.frontends.ring_demo import main

    n, Tw, n_thr = 24, 2, 48
    summary = main(["--n", str(n), "--twist", str(Tw), "--threshold-n", str(n_thr), "--out", str(tmp_path)])
    text = capsys.readouterr().out

    printed = {}
    for key, label in (("R_eq", "R_eq"), ("F_axial", "F_axial"), ("tilt", "tilt (rad)")):
        m = re.search(rf"^\s*{re.escape(label)}\s+(\S+)\s+(\S+)\s+(\S+)\s*$", text, re.M)
        assert m, f"row {label!r} missing from\n{text}"
        printed[key] = float(m.group(3))
        assert printed[key] == pytest.approx(summary["rel_diff"][key], rel=1e-3, abs=1e-12)

    # Second-order bounds at n = 24, with ε = (Δs/R)² = (2π/n)² = 0.0685:
    # - R_eq is the mean radius of the centerline points, the vertices of an n-gon with sides ≈ Δs
    #   (the stretch strain is O(F/b) ~ 1e-3 · tilt): R_eq/R = (π/n)/sin(π/n) = 1 + ε/24 + O(ε²),
    #   so |rel| ≈ ε/24 = 2.9e-3; allow 1.5× that, 4.3e-3.
    # - F_axial and tilt (sin β = F/b): the discrete relative rotation of neighbouring triads is an
    #   angle φ with φ² = (1 + Tw²)ε; the curvature of eq. (88) is K₃ = (Tw/R)·sin φ/φ and the
    #   link frame of eq. (89) contributes D̃³ ≈ cos φ D³, so F, which balances N·t = R F, is low by
    #   C ε with C ≈ (1 + Tw²)(1/6 + 1/2) + 1/6 = 3.5 at Tw = 2 (the measured coefficient is 3.4 at
    #   n = 100 and 3.2 at n = 24): |rel| ≈ 0.24; allow 1.5× that, 0.36.
    eps = (2 * math.pi / n) ** 2
    assert abs(printed["R_eq"]) < 1.5 * eps / 24
    C = (1 + Tw**2) * (1 / 6 + 1 / 2) + 1 / 6
    assert abs(printed["F_axial"]) < 1.5 * C * eps
    assert abs(printed["tilt"]) < 1.5 * C * eps
    assert printed["F_axial"] < 0 and printed["tilt"] < 0  # discrete F and β come out low

    assert summary["relax"]["converged"]
    # Michell's threshold of the discrete ring, on its own n = 48 (at n = 24, 45° of twist per link at
    # threshold, it is outside the asymptotic range: −14 %). It lies below √3 a/a₃ by the O(Δs²) error,
    # C ε with ε = (2π/n)² and C = 0.97 (scripts/results/michell_threshold.json: threshold − Richardson
    # = −0.0397, −0.0098 turns at n = 50, 100, a ratio of 4.04), plus the finite-b shift −0.164/b turns
    # (−0.12 % at b = 54): together −(ε + 0.0012) to within 3 %, −1.83 % at n = 48 (measured −1.78 %).
    # Asserted within a factor 1.5 of that either way; mode 2 is Michell's.
    predicted = -((2 * math.pi / n_thr) ** 2 + 0.0012)
    assert summary["michell_threshold"]["n"] == n_thr
    assert summary["michell_threshold"]["mode"] == 2
    assert 1.5 * predicted < summary["michell_threshold"]["rel_diff"] < predicted / 1.5
    assert re.search(r"unstable Fourier mode\s+2\s*$", text, re.M)
    # Smoke checks of the outputs: the picture is written (a non-empty PNG; its content is not checked
    # here, `plot_rod` is tested above) and the summary file holds the returned numbers.
    png = tmp_path / "ring.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["rel_diff"] == summary["rel_diff"]
