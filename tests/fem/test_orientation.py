"""Paper t = t2·t1 orientation vs reference-vector orientation; vertical special case.

Tolerances: rotation matrices built two ways agree to the rounding of a few products of
unit-size numbers (1e-15 where the formula is the same, 1e-12 where one side is built
from a projected and normalised vector, whose rounding is amplified by 1/|projection|,
up to ~1e3 for the random axes here); element matrices then inherit it relative to
their largest entry.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem
from cmrobot.fem.orientation import (
    paper_rotation,
    reference_vector_rotation,
    reference_vector_to_roll,
    roll_to_reference_vector,
)

MAT = fem.ALUMINIUM_6061_T6
SEC = fem.rectangle(0.02, 0.05)  # unequal Iy, Iz so orientation matters


def random_axes(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def test_paper_general_case_matches_printed_formula():
    l, m, n = 0.36, 0.48, 0.8
    lam = math.hypot(l, m)
    a = 0.7
    t1 = np.array([[l, m, n], [-m / lam, l / lam, 0], [-n * l / lam, -m * n / lam, lam]])
    t2 = np.array([[1, 0, 0], [0, math.cos(a), math.sin(a)], [0, -math.sin(a), math.cos(a)]])
    assert_allclose(paper_rotation(np.array([l, m, n]), a), t2 @ t1, rtol=0, atol=1e-15)


def test_paper_vertical_special_case_matches_printed_formula():
    a = 0.7
    c, s = math.cos(a), math.sin(a)
    assert_allclose(paper_rotation(np.array([0.0, 0.0, 1.0]), a),
                    [[0, 0, 1], [-s, c, 0], [-c, -s, 0]], rtol=0, atol=1e-15)
    t = paper_rotation(np.array([0.0, 0.0, -1.0]), a)  # downward member: right-handed, x = -Z
    assert_allclose(t @ t.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(t) == pytest.approx(1.0, abs=1e-15)
    assert_allclose(t[0], [0, 0, -1], atol=0)  # exact zeros and ones


def test_roll_and_reference_vector_give_identical_frames_random():
    rng = np.random.default_rng(42)
    for axis in random_axes(rng, 300):
        a = rng.uniform(-math.pi, math.pi)
        t_paper = paper_rotation(axis, a)
        for ax in ("z", "y"):
            ref = roll_to_reference_vector(axis, a, ax)
            ref_perturbed = 2.5 * ref + rng.normal() * axis  # component along the axis is projected out
            assert_allclose(reference_vector_rotation(axis, ref_perturbed, ax), t_paper, rtol=0, atol=1e-12)
        # and back: roll angle recovered from a reference vector
        assert_allclose(reference_vector_to_roll(axis, t_paper[2]), a, rtol=0, atol=1e-12)


def test_roll_and_reference_vector_give_identical_element_matrices():
    rng = np.random.default_rng(7)
    for _ in range(100):
        xi = rng.normal(size=3)
        xj = xi + rng.normal(size=3)
        axis = (xj - xi) / np.linalg.norm(xj - xi)
        a = rng.uniform(-math.pi, math.pi)
        for form in fem.FORMULATIONS:
            e1 = fem.element_matrices(xi, xj, MAT, SEC, form, roll_rad=a)
            e2 = fem.element_matrices(xi, xj, MAT, SEC, form, ref_vector=roll_to_reference_vector(axis, a))
            assert_allclose(e2.stiffness, e1.stiffness, rtol=0, atol=1e-12 * np.abs(e1.stiffness).max())
            assert_allclose(e2.mass, e1.mass, rtol=0, atol=1e-12 * np.abs(e1.mass).max())


@pytest.mark.parametrize("n", [1.0, -1.0])
def test_vertical_member_both_methods_agree(n):
    axis = np.array([0.0, 0.0, n])
    for a in np.linspace(-3.0, 3.0, 13):
        tp = paper_rotation(axis, a)
        ref = roll_to_reference_vector(axis, a)
        assert_allclose(reference_vector_rotation(axis, ref), tp, atol=1e-12)
        assert_allclose(reference_vector_to_roll(axis, ref), a, atol=1e-12)
        e1 = fem.element_matrices([0, 0, 0], 0.3 * axis, MAT, SEC, roll_rad=a)
        e2 = fem.element_matrices([0, 0, 0], 0.3 * axis, MAT, SEC, ref_vector=ref)
        assert_allclose(e2.stiffness, e1.stiffness, atol=1e-12 * np.abs(e1.stiffness).max())


def test_vertical_special_case_is_discontinuous_reference_vector_is_not():
    eps = 1e-7
    vertical = np.array([0.0, 0.0, 1.0])
    for phi, jump in ((0.0, 0.0), (math.pi / 2, math.pi / 2), (math.pi, math.pi)):
        near = np.array([eps * math.cos(phi), eps * math.sin(phi), 1.0])
        near /= np.linalg.norm(near)
        y_near = paper_rotation(near, 0.0)[1]
        y_vert = paper_rotation(vertical, 0.0)[1]
        # local y tends to (-sin phi, cos phi, 0) (within O(eps) = 1e-7 at this tilt) but the special
        # case uses (0, 1, 0)
        assert_allclose(y_near, [-math.sin(phi), math.cos(phi), 0.0], atol=1e-6)
        assert_allclose(math.acos(np.clip(y_near @ y_vert, -1, 1)), jump, atol=1e-6)
        # reference-vector frame with a fixed reference is continuous through the vertical: the
        # frames 1e-7 rad apart differ by O(eps_angle) = 1e-7, checked at 1e-6
        ref = np.array([1.0, 0.0, 0.0])
        assert_allclose(reference_vector_rotation(near, ref), reference_vector_rotation(vertical, ref), atol=1e-6)
    # the jump is an O(1) change of the lateral (bending) stiffness for a rectangular section:
    # the horizontal translation block swaps 12EIz/L^3 and 12EIy/L^3 between the x and y directions
    near = np.array([0.0, eps, 1.0]) / math.hypot(eps, 1.0)
    K_near = fem.element_matrices([0, 0, 0], 0.3 * near, MAT, SEC, roll_rad=0.0).stiffness[:2, :2]
    K_vert = fem.element_matrices([0, 0, 0], 0.3 * vertical, MAT, SEC, roll_rad=0.0).stiffness[:2, :2]
    assert np.abs(K_near - K_vert).max() > 0.5 * np.abs(K_vert).max()
    K_near = fem.element_matrices([0, 0, 0], 0.3 * near, MAT, SEC, ref_vector=(1, 0, 0)).stiffness[:2, :2]
    K_vert = fem.element_matrices([0, 0, 0], 0.3 * vertical, MAT, SEC, ref_vector=(1, 0, 0)).stiffness[:2, :2]
    assert np.abs(K_near - K_vert).max() < 1e-5 * np.abs(K_vert).max()  # O(eps) = 1e-7 change, 1e-5 bound


def test_block_rotation_and_global_transformation():
    rng = np.random.default_rng(3)
    axis = random_axes(rng, 1)[0]
    t = paper_rotation(axis, 0.3)
    R = fem.block_rotation(t)
    assert_allclose(R @ R.T, np.eye(12), atol=1e-15)
    em = fem.element_matrices([0, 0, 0], 0.5 * axis, MAT, SEC, roll_rad=0.3)
    Kl = fem.local_stiffness(fem.BeamProperties.from_material_section(MAT, SEC), 0.5)
    # the same triple product (and its inverse): rounding of 24-term sums of entries spanning
    # EA/L to EI/L^3 ~ 1e6 in ratio -> ~1e-14 x 1e6 of the largest: 1e-9
    assert_allclose(em.stiffness, R.T @ Kl @ R, atol=1e-9 * np.abs(Kl).max())
    assert_allclose(R @ em.stiffness @ R.T, Kl, atol=1e-9 * np.abs(Kl).max())


def test_reference_vector_parallel_to_axis_rejected():
    with pytest.raises(fem.FEMInputError, match="parallel"):
        reference_vector_rotation(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]))
    with pytest.raises(fem.FEMInputError, match="'x'"):
        reference_vector_rotation(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), "x")
