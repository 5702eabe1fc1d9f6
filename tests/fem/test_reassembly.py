"""FrameAssembler: the same system as a fresh assembly, for any geometry of the same frame.

The reference is an independent construction: the frame is built from scratch (nodes,
elements, hinges, masses) at each pose of a two-part mechanism, and assembled by
``Frame.assemble``; the assembler, built once at another pose, must give the same
matrices at that pose. Tolerance: both sum the same element terms in another order and
rotate the same local matrices (12 x 12 products of unit rotations): round-off, 1e-13
relative to the largest entry.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cmrobot import fem
from cmrobot.fem.reassembly import FrameAssembler

STEEL = fem.Material(210e9, 81e9, 7850.0)


def _rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _mechanism(angle_rad: float, yaw_rad: float = 0.0) -> fem.Frame:
    """A clamped L-shaped post and an arm pinned to it about x at (0, 0, 1); the arm (with an
    eccentric motor) is turned by ``angle_rad`` about the pin, the whole by ``yaw_rad`` about z."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    arm = yaw @ _rotation_x(angle_rad)
    f = fem.Frame()
    base = f.add_node(*(yaw @ [0.0, 0.0, 0.0]), name="base")
    top = f.add_node(*(yaw @ [0.0, 0.0, 1.0]), name="top")
    f.add_member(base, top, 3, STEEL, fem.tube(0.05, 0.004), ref_vector=yaw @ [1.0, 0.0, 0.0])
    pin = f.add_node(*(yaw @ [0.0, 0.0, 1.0]), name="pin")
    tip = f.add_node(*(yaw @ [0.0, 0.0, 1.0] + arm @ [0.0, 0.8, 0.0]), name="tip")
    side = f.add_member(pin, tip, 4, STEEL, fem.hollow_rectangle(0.04, 0.07, 0.003), ref_vector=arm @ [0.0, 0.0, 1.0]).nodes[2]
    brace = f.add_node(*(yaw @ [0.0, 0.0, 1.0] + arm @ [0.0, 0.4, 0.2]))
    f.add_element(side, brace, STEEL, fem.rectangle(0.02, 0.03), ref_vector=arm @ [1.0, 0.0, 0.0])
    f.add_hinge(top, pin, yaw @ [1.0, 0.0, 0.0], stiffness_nm_per_rad=4e4, name="pin")
    end = f.add_node(*(yaw @ [0.0, 0.0, 1.0] + arm @ [0.0, 0.8, 0.0]))
    stub = f.add_node(*(yaw @ [0.0, 0.0, 1.0] + arm @ [0.0, 0.9, 0.0]))
    f.add_element(end, stub, STEEL, fem.rectangle(0.03, 0.03), ref_vector=arm @ [0.0, 0.0, 1.0])
    f.add_hinge(tip, end, arm @ [0.0, 0.0, 1.0], locked=True, name="weld")
    inertia = arm @ np.diag([0.02, 0.01, 0.03]) @ arm.T
    f.add_mass(tip, 6.0, inertia_kgm2=inertia, offset_m=arm @ [0.05, 0.02, -0.1], name="motor")
    f.add_mass(top, 2.0, inertia_kgm2=(1e-3, 2e-3, 3e-3), name="bearing")
    f.fix(base)
    return f


def _assert_same(ours: fem.AssembledSystem, reference: fem.AssembledSystem) -> None:
    for name in ("stiffness", "mass", "stiffness_full", "mass_full", "transform"):
        a, b = getattr(ours, name).toarray(), getattr(reference, name).toarray()
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max(), err_msg=name)
    assert ours.dof_labels == reference.dof_labels
    np.testing.assert_allclose(ours.node_xyz_m, reference.node_xyz_m, atol=1e-15)


def test_the_frame_own_geometry_gives_the_fresh_assembly():
    frame = _mechanism(0.3)
    _assert_same(FrameAssembler(frame).assemble(frame.geometry()), frame.assemble(check=False))


@pytest.mark.parametrize("angle_rad, yaw_rad", [(-0.7, 0.0), (1.1, 0.4), (2.9, -2.0)])
def test_another_pose_gives_the_system_built_from_scratch_there(angle_rad, yaw_rad):
    assembler = FrameAssembler(_mechanism(0.3))
    there = _mechanism(angle_rad, yaw_rad)
    ours = assembler.assemble(there.geometry())
    _assert_same(ours, there.assemble(check=False))
    _assert_same(_mechanism(0.3).with_geometry(there.geometry()).assemble(check=False), there.assemble(check=False))
    # and the frequencies follow (the pose changes them: the motor's lever arm turns)
    np.testing.assert_allclose(fem.modal_analysis(ours, 6).frequencies_hz, fem.modal_analysis(there.assemble(), 6).frequencies_hz, rtol=1e-10)


@pytest.mark.parametrize("angle_rad, yaw_rad", [(-0.7, 0.0), (2.9, -2.0)])
def test_an_unchecked_rigidly_moved_geometry_gives_the_checked_bits(angle_rad, yaw_rad):
    """``checked=False`` (a sweep's geometries, moved rigidly from a checked one) skips only the
    validation: the same matrices, bit for bit, and the output matrix read from T's rows is T's rows."""
    assembler = FrameAssembler(_mechanism(0.3))
    geometry = _mechanism(angle_rad, yaw_rad).geometry()
    checked, unchecked = assembler.assemble(geometry), assembler.assemble(geometry, checked=False)
    for name in ("stiffness", "mass", "stiffness_full", "mass_full", "transform"):
        assert np.array_equal(getattr(unchecked, name).toarray(), getattr(checked, name).toarray()), name
    dofs = [(n, d) for n in range(checked.n_nodes) for d in ("ux", "uz", "ry")]
    rows = [checked.dof_index(n, d) for n, d in dofs]
    assert np.array_equal(checked.output_matrix(dofs), checked.transform.toarray()[rows])
    in_csc = dataclasses.replace(checked, transform=checked.transform.tocsc())  # any sparse format of T
    assert np.array_equal(in_csc.output_matrix(dofs), checked.transform.toarray()[rows])


def test_a_changed_length_gets_new_local_matrices():
    frame = _mechanism(0.3)
    geometry = frame.geometry()
    moved = geometry.node_xyz_m.copy()
    tip = [n.index for n in frame.nodes if n.name == "tip"][0]
    stretched = frame.geometry()
    # stretch the last arm element along its axis (the hinged end node moves with it)
    element = [e for e in frame.elements if e.node_j == tip][0]
    axis = stretched.element_rotations[element.index][0]
    for node in (tip, frame.hinges[1].slave):
        moved[node] = moved[node] + 0.05 * axis
    stub = frame.elements[-1].node_j
    moved[stub] = moved[stub] + 0.05 * axis
    g = fem.FrameGeometry(moved, geometry.element_rotations, geometry.hinge_axes, geometry.mass_inertias_kgm2, geometry.mass_offsets_m)
    _assert_same(FrameAssembler(frame).assemble(g), frame.with_geometry(g).assemble(check=False))


def test_bad_geometry_is_refused_with_the_entity_named():
    frame = _mechanism(0.3)
    assembler = FrameAssembler(frame)
    good = frame.geometry()
    with pytest.raises(fem.FEMInputError, match="shape"):
        assembler.assemble(fem.FrameGeometry(good.node_xyz_m[:-1], good.element_rotations, good.hinge_axes,
                                             good.mass_inertias_kgm2, good.mass_offsets_m))
    twisted = good.element_rotations.copy()
    twisted[2] = twisted[2] @ _rotation_x(0.1)  # local x no longer along the element
    with pytest.raises(fem.FEMInputError, match="element 2"):
        assembler.assemble(fem.FrameGeometry(good.node_xyz_m, twisted, good.hinge_axes, good.mass_inertias_kgm2, good.mass_offsets_m))
    apart = good.node_xyz_m.copy()
    apart[frame.hinges[0].slave :] += 1e-3  # the whole arm moved off the pin
    with pytest.raises(fem.FEMInputError, match="hinge 0"):
        frame.with_geometry(fem.FrameGeometry(apart, good.element_rotations, good.hinge_axes, good.mass_inertias_kgm2, good.mass_offsets_m))
    nan = good.mass_offsets_m.copy()
    nan[0, 1] = np.nan
    with pytest.raises(fem.FEMInputError, match="finite"):
        assembler.assemble(fem.FrameGeometry(good.node_xyz_m, good.element_rotations, good.hinge_axes, good.mass_inertias_kgm2, nan))


def test_many_geometries_in_a_row_each_give_their_own_system():
    """The assembler's patterns survive use: assembling pose after pose (the matrices drop the
    entries that are zero in a geometry) still gives each pose's fresh assembly."""
    assembler = FrameAssembler(_mechanism(0.0))
    for angle_rad, yaw_rad in ((0.0, 0.0), (0.9, 0.3), (0.0, 0.0), (-1.3, 1.0)):
        there = _mechanism(angle_rad, yaw_rad)
        _assert_same(assembler.assemble(there.geometry()), there.assemble(check=False))


def test_each_system_has_its_own_valid_csr_matrices():
    """The matrices are shallow copies of a checked template given their own arrays: each passes
    scipy's full format check, and spoiling one system's arrays leaves the next system intact;
    the hinges' labels and axes are the fresh assembly's."""
    assembler = FrameAssembler(_mechanism(0.0))
    names = ("stiffness", "mass", "stiffness_full", "mass_full", "transform")
    first = assembler.assemble(_mechanism(0.4, 0.2).geometry())
    for name in names:
        matrix = getattr(first, name)
        matrix.check_format(full_check=True)
        assert matrix.has_canonical_format, name
        matrix.data[:], matrix.indices[:], matrix.indptr[:] = np.nan, 0, 0
    there = _mechanism(-0.7, 0.5)
    second, fresh = assembler.assemble(there.geometry()), there.assemble(check=False)
    _assert_same(second, fresh)
    assert second.hinge_labels.keys() == fresh.hinge_labels.keys()
    for index, (label, master, slave, axis) in second.hinge_labels.items():
        assert (label, master, slave) == fresh.hinge_labels[index][:3]
        np.testing.assert_allclose(axis, fresh.hinge_labels[index][3], rtol=0, atol=1e-15)  # unit axes turned: round-off
