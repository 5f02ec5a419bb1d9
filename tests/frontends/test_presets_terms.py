"""The presets with energy terms (`plectoneme`, `flagellum`, `linked-rings`) and the config keys of the
terms and shapes they use (contact, clamp, motor, body force; helix, hopf): the scenes they build, short
runs, and one-line errors for bad values.

The runs are a few steps of small versions (n = 16, few nodes) so that the file stays fast; the full
presets are timed in docs/cli.md."""

import math
import tomllib

import numpy as np
import pytest

import jaxrod
from jaxrod import presets
from jaxrod.analysis.topology import linking_number, twist
from jaxrod.frontends import cli
from jaxrod.loads.contact import Contact
from jaxrod.loads.terms import BodyForce, Motor, Tether

NEW = ("plectoneme", "flagellum", "linked-rings")
# a small version of each, and an explicit step short enough for the midpoint stepper
SMALL = dict(n=16, method="midpoint", dt=1e-4, t1=2e-4, save_every=1)


def kinds(scene):
    return [type(t).__name__ for t in scene.terms]


def test_new_presets_resolve_and_build_with_their_terms():
    for name in NEW:
        assert presets.config(name) == presets.PRESETS[name], name
        assert name in presets.DESCRIPTIONS
        cfg = presets.config(name)
        assert presets.check_run(cfg) == round(cfg["t1"] / cfg["dt"])

    plect = presets.build(presets.config("plectoneme"))
    assert plect.kind == "stokes" and plect.rod.closed and plect.rod.n_triads == 120
    (contact,) = plect.terms
    assert isinstance(contact, Contact)
    h = 10.0 / 32
    assert float(contact.distance) == pytest.approx(2.5 * h)  # 2 a_t, a_t = 1.25 c, c = h
    assert float(contact.stiffness) == 10.0
    assert round(float(twist(plect.rod))) == 14 and 14 > 5 * math.sqrt(3) * 0.3 / 0.2  # 5.4x Michell's

    flag = presets.build(presets.config("flagellum"))
    assert not flag.rod.closed and kinds(flag) == ["Tether", "Motor"]
    tether, motor = flag.terms
    assert tether.points == (0,) and not tether.triads
    np.testing.assert_allclose(tether.targets[0], flag.rod.X[0])  # clamped where it starts
    assert motor.triad == 0 and float(motor.rate) == 0.3
    np.testing.assert_allclose(motor.axis, [0.0, 0.0, 1.0])  # the helix axis
    np.testing.assert_allclose(motor.target(0.0), flag.rod.D[0])

    rings = presets.build(presets.config("linked-rings"))
    assert rings.several and len(rings.rods) == 2 and kinds(rings) == ["Contact"]
    A, B = (np.asarray(r.X) for r in rings.rods)
    assert abs(float(linking_number(A, B))) == pytest.approx(1.0, abs=1e-8)  # a Hopf link
    gap = np.min(np.linalg.norm(A[:, None] - B[None], axis=-1))
    assert gap > float(rings.terms[0].distance)  # not in contact at the start
    assert [round(float(twist(r))) for r in rings.rods] == [5, 5]
    centroid = np.concatenate([A, B]).mean(0)
    np.testing.assert_allclose(centroid, 5.0, atol=1e-12)  # the pair centred in the box
    rings2 = presets.build(presets.config("linked-rings", twist2=3, offset=1.5))
    assert [round(float(twist(r))) for r in rings2.rods] == [5, 3]


def test_terms_follow_the_keys():
    """Each term is there exactly when its key is non-zero; a key that needs another is dropped with it."""
    assert presets.build(presets.config("plectoneme", contact_stiffness=0.0, n=16)).terms == ()
    cfg = presets.config("flagellum", motor_rate=0.0)
    assert "motor_stiffness" not in cfg and kinds(presets.build(cfg)) == ["Tether"]
    cfg = presets.config("relax", force_z=-0.5, contact_stiffness=2.0, contact_distance=0.3)
    scene = presets.build(cfg)
    assert kinds(scene) == ["Contact", "BodyForce"] and float(scene.terms[0].distance) == 0.3
    np.testing.assert_allclose(scene.terms[1].force, [0.0, 0.0, -0.5])
    dry = presets.config("relax", contact_stiffness=1.0)  # dry: d = 2Δs
    assert presets.contact_distance(dry) == pytest.approx(2 * 2 * math.pi * 2.5 / 64)
    straight = presets.build(presets.config("helix", clamp_stiffness=3.0, motor_rate=-1.0))
    assert isinstance(straight.terms[0], Tether) and isinstance(straight.terms[1], Motor)
    assert isinstance(BodyForce((0.0, 0.0, 1.0)), BodyForce)
    for name in ("michell", "michell-stokes", "relax", "helix"):  # the old presets have no terms
        assert presets.build(presets.config(name, **({"n": 16} if name.startswith("m") else {}))).terms == ()


@pytest.mark.slow  # ~45 s on 2 cores (three CLI runs, each compiling its chunk); make test budget
def test_short_runs(tmp_path, capsys):
    """`jaxrod run` of flagellum and linked-rings (explicit steps) and `presets.run` of plectoneme with its
    own RKC stepper, each to a file."""
    out = tmp_path / "flag.h5"
    argv = ["run", "flagellum", "--set", "nodes=32", "--set", "rod_length=6.0", "--no-progress", "--no-cache"]
    argv += [x for k, v in SMALL.items() for x in ("--set", f"{k}={v}")]
    assert cli.main([*argv, "--out", str(out)]) == 0, capsys.readouterr().err
    tr = jaxrod.load(out)
    assert len(tr) == 3 and np.all(np.isfinite(tr.X))
    # the preset's own stepper (RKC), one step, with contact
    tr = presets.run(presets.config("plectoneme", n=16, nodes=48, t1=0.1), tmp_path / "p.h5", progress=False)
    assert len(tr) == 2 and np.all(np.isfinite(tr.X)) and tr.energy[-1] <= tr.energy[0]
    # two rods, through the command line, to a file of several rods
    out = tmp_path / "rings.h5"
    argv = ["run", "linked-rings", "--set", "nodes=40", "--no-progress", "--no-cache", "--out", str(out)]
    assert cli.main(argv + [x for k, v in SMALL.items() for x in ("--set", f"{k}={v}")]) == 0
    assert "3 frames" in capsys.readouterr().out
    tr = jaxrod.load(out)
    assert tr.several and tr.n_rods == 2 and len(tr) == 3
    assert all(np.all(np.isfinite(X)) for X in tr.X)


def test_presets_listing_shows_them(capsys):
    assert cli.main(["presets"]) == 0
    text = capsys.readouterr().out
    for name in NEW:
        assert name in text and presets.DESCRIPTIONS[name] in text
    for key in ("contact_stiffness", "contact_distance", "motor_rate", "clamp_stiffness", "pitch", "offset"):
        assert key in text
    assert "contact_stiffness ≠ 0" in text and "shape=straight/helix, motor_rate ≠ 0" in text  # needs
    for name in NEW:
        assert cli.main(["presets", name]) == 0
        toml = capsys.readouterr().out
        assert tomllib.loads(toml.split("\n", 1)[1]) == presets.config(name)


@pytest.mark.parametrize(
    "preset, key, value, pattern",
    [
        ("plectoneme", "contact_stiffness", -1.0, r"contact_stiffness must be a finite number ≥ 0"),
        ("plectoneme", "contact_distance", -1.0, r"contact_distance must be a finite number ≥ 0"),
        ("relax", "contact_distance", 0.5, r"contact_distance is used only with contact_stiffness ≠ 0"),
        ("flagellum", "motor_stiffness", 0.0, r"motor_stiffness must be .*> 0"),
        ("flagellum", "motor_rate", math.nan, r"motor_rate must be a finite number"),
        ("flagellum", "clamp_stiffness", -2.0, r"clamp_stiffness must be a finite number ≥ 0"),
        ("flagellum", "pitch", -3.0, r"pitch must be a finite number > 0"),
        ("flagellum", "rod_length", 30.0, r"the helix spans .* < length = 10"),
        ("flagellum", "twist", 3, r"twist .*applies to shape=ring/hopf only"),
        (
            "plectoneme",
            "motor_rate",
            1.0,
            r"motor_rate .*applies to shape=straight/helix only, not to shape 'ring'",
        ),
        ("plectoneme", "clamp_stiffness", 1.0, r"clamp_stiffness .*applies to shape=straight/helix"),
        ("plectoneme", "offset", 1.0, r"offset .*applies to shape=hopf only"),
        ("plectoneme", "pitch", 1.0, r"pitch .*applies to shape=helix only"),
        (
            "linked-rings",
            "offset",
            2.0,
            r"offset \(the distance between the rings' centres, in radii\) must be < 2",
        ),
        ("linked-rings", "twist2", 1.5, r"twist2 must be an integer"),
        ("linked-rings", "radius", 3.5, r"the hopf spans 10\.5 along x, which must be < length = 10"),
        ("linked-rings", "contact_distance", 2.5, r"points .* apart .*within the contact distance d = 2\.5"),
        ("michell", "force_z", math.inf, r"force_z must be a finite number"),
    ],
)
def test_bad_values_are_one_line_config_errors(preset, key, value, pattern):
    with pytest.raises(presets.ConfigError, match=pattern) as e:
        presets.config(preset, **{key: value})
    assert e.value.key == key and "\n" not in str(e.value)


def test_flagellum_motor_without_rate_is_an_error(tmp_path, capsys):
    rc = cli.main(
        [
            "run",
            "relax",
            "--set",
            "shape=helix",
            "--set",
            "motor_stiffness=2",
            "--out",
            str(tmp_path / "a.h5"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "motor_stiffness is used only with motor_rate ≠ 0" in err[0], err
