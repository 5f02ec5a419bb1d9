"""Contact in motion (scripts/validation/validate_contact.py, docs/terms.md): a twisted ring that writhes into
self-contact, and two linked rings that both buckle, keep their linking numbers while contact holds their
strands apart; the energy, contact included, never rises in Stokes."""

import numpy as np
import pytest

from jaxrod._reference import contact as vc


def assert_falls(E):
    E = np.asarray(E)
    assert np.all(np.diff(E) <= 1e-13 * E[0]), np.max(np.diff(E))  # dissipative, to round-off of E


@pytest.mark.slow  # ~2 min on 2 cores
def test_self_contact_keeps_the_linking_number_of_a_ten_turn_ring():
    """The 10-turn ring of tests/loads/test_stress.py (Michell's threshold 2.6 turns) at 144 nodes with
    contact: through t = 60 it writhes past Wr = 2 into self-contact, Lk = Tw + Wr stays 10 to 1e-6 at
    every frame (exact polygon formulas; a strand passage would change it by 2), the non-neighbouring
    strands (points more than 15 apart along the ring) stay at least 0.85 d apart (measured 0.63 for
    d = 0.6; the bound leaves room for the overlap F/(2k) of a pair pressed by the bending load), and
    the energy with contact falls monotonically.

    At 144 nodes the twist (25° per link) is resolved. At the 48 nodes of test_stress.py (75° per link) Lk
    drops from 10 to 2 near t = 30 with or without contact, and no strands meet (smallest distance of
    non-neighbours 0.64 with contact): the rotation between neighbouring triads grows past 90°, where
    the discrete twist energy ½a₃(sin ψ/Δs)² of eq. (68) peaks, to 180°, and the triads slip by whole
    turns (measured by scripts/validation/validate_contact.py). That is a resolution limit of the rod, not a
    strand passage; without contact, the 144-node ring's strands come to 0.10 apart (a sixth of d), and
    its writhe reaches 4.8 instead of 2.9."""
    tr = vc.run(vc.self_contact_scene(144, True), 60.0)
    s = vc.ring_series(tr, 15)
    assert np.max(np.abs(np.array(s["Lk"]) - 10.0)) < 1e-6
    assert s["writhe"][-1] > 2.0  # it buckled into contact
    assert min(s["min_gap"]) > 0.85 * vc.DISTANCE
    assert max(s["max_link_angle_deg"]) < 45.0  # the twist stays resolved
    assert_falls(s["energy"])


@pytest.mark.slow  # ~2 min on 2 cores
def test_linked_rings_keep_their_linking_number_while_both_buckle():
    """A Hopf link of two rings, each with 5 turns of twist (above Michell's 2.6), with contact in one
    Stokes field: through t = 50 both buckle (writhe past 0.5 each), their mutual linking number stays
    −1 to 1e-10 at every frame (Gauss's integral of two polygons, exact; it is an integer unless one
    ring passes through the other), each ring's own Lk stays 5, the rings stay at least 0.85 d apart,
    and the energy falls monotonically."""
    tr = vc.run(vc.hopf_scene(contact=True), 50.0)
    s = vc.hopf_series(tr)
    assert np.max(np.abs(np.array(s["mutual_Lk"]) + 1.0)) < 1e-10
    assert min(s["writhe"][-1]) > 0.5
    assert np.max(np.abs(np.array(s["Lk"]) - 5.0)) < 1e-6
    assert min(s["min_distance"]) > 0.85 * vc.DISTANCE
    assert_falls(s["energy"])
