"""The published targets file: complete entries, bands, and the paper's own arithmetic."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.errors import InputError, ModelError
from cmrobot.paper import COMPARISONS, _parse, load_targets

UNITS = {"kg m^2", "%", "mm", "1"}


def test_every_target_has_a_citation_a_unit_and_a_positive_band():
    paper = load_targets()
    assert len(paper.targets) == 33  # 16 range ends, 6 changes, 6 amplitudes, 4 factors, 1 ratio
    for t in paper.targets:
        assert t.unit in UNITS, t.name
        assert t.citation.source in paper.sources and t.citation.where, t.name
        assert t.comparison in COMPARISONS, t.name
        if t.comparison == "within_band":
            assert t.band.size > 0 and t.half_width > 0, t.name
        else:
            assert t.band is None, t.name
            with pytest.raises(InputError, match="no band"):
                t.within(t.value)
    for item in (*paper.claims, *paper.inconsistencies):
        assert item.citation.source in paper.sources and item.citation.where, item.name
    assert paper.sources["companion"]["doi"] == "10.1177/1729881420954043"


def test_quotes_carry_the_numbers():
    """A paper quote shows the number it is cited for (the range ends as whole kg m^2)."""
    for t in load_targets().targets:
        if t.citation.quote and t.group != "frequency_ratio":
            shown = f"{abs(t.value):g}" if t.group != "residual_vibration" else f"{t.value:.3f}"
            assert shown in t.citation.quote, (t.name, shown, t.citation.quote)


def test_the_groups_the_fit_and_the_report_use():
    paper = load_targets()
    ranges = paper.group("inertia_range")
    assert {(t.config, t.quantity, t.statistic) for t in ranges} == {
        (c, q, s) for c in "ABCD" for q in ("Jx", "Jz") for s in ("min", "max")}
    for t in ranges:
        np.testing.assert_allclose(t.half_width, 0.10 * t.value, rtol=1e-15)
    changes = paper.group("inertia_change")
    assert {t.name: t.half_width for t in changes} == {f"inertia_change.D.{q}.{s}": (3.0 if q == "Jx" else 5.0)
                                                      for q in ("Jx", "Jz") for s in ("mean", "max", "min")}
    np.testing.assert_allclose(paper.target("frequency_ratio.D.first").value, 135.94, rtol=0)
    factors = {t.quantity: t.value for t in paper.group("section_factor")}
    assert factors == {"fIy": 0.009, "fIz": 0.008, "fA": 2.2, "fJ": 0.017}
    with pytest.raises(InputError, match="inertia_range.A.Jx.min"):
        paper.target("inertia_range.A.Jx.mean")
    with pytest.raises(InputError, match="groups are"):
        paper.group("table7")


def test_table6_bands_are_the_papers_own_spread():
    paper = load_targets()
    for axis in "YZ":
        values = [t.value for t in paper.group("residual_vibration") if t.name.startswith(f"residual_vibration.D.{axis}.")]
        assert len(values) == 3
        for t in paper.group("residual_vibration"):
            if t.name.startswith(f"residual_vibration.D.{axis}."):
                np.testing.assert_allclose(t.half_width, max(values) - min(values), rtol=1e-12)


def test_only_the_flagged_change_contradicts_the_ranges():
    """The change of each range end implied by Figures 8 and 11 lies in the band of Table 5's
    printed change exactly for the consistent ones; Jx max does not (90 x 0.7897 < 73)."""
    paper = load_targets()
    for t in paper.group("inertia_change"):
        if t.statistic == "mean":
            continue  # the figures give no mean
        a = paper.target(f"inertia_range.A.{t.quantity}.{t.statistic}").value
        d = paper.target(f"inertia_range.D.{t.quantity}.{t.statistic}").value
        implied = 100.0 * (d - a) / a
        assert t.within(implied) == t.consistent, (t.name, implied, t.value)
    inconsistency = next(i for i in paper.inconsistencies if i.name == "table5_jx_max")
    assert inconsistency.targets == ("inertia_change.D.Jx.max",)
    assert 90.0 * (1 + paper.target("inertia_change.D.Jx.max").value / 100) < paper.target("inertia_range.D.Jx.min").value


def test_scaled_error_and_verdict():
    t = load_targets().target("inertia_range.A.Jz.min")  # 20 kg m^2, band 2 kg m^2
    np.testing.assert_allclose([t.scaled_error(21.0), t.scaled_error(17.0)], [0.5, -1.5], rtol=1e-15)
    assert t.within(22.0) and not t.within(22.0001)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["targets"][0].pop("unit"), "unit is missing"),
    (lambda d: d["targets"][0].update(band={"relative": 0.0}), "must be a positive number"),
    (lambda d: d["targets"][0].update(band={"percent": 3}), "band must be"),
    (lambda d: d["targets"][0].update(citation={"source": "blog", "where": "x"}), "citation must give source"),
    (lambda d: d["targets"][0].update(comparison="roughly"), "comparison 'roughly'"),
    (lambda d: d["targets"][1].update(name=d["targets"][0]["name"]), "duplicate target names"),
    (lambda d: d["targets"][0].update(inconsistency="nope"), "unknown inconsistency 'nope'"),
    (lambda d: d["limits"][0].update(targets=["inertia_range.E.Jz.min"]), "unknown targets"),
])
def test_malformed_entries_are_named(change, message):
    import copy
    from importlib import resources

    import yaml

    data = yaml.safe_load((resources.files("cmrobot.paper") / "targets.yaml").read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    change(data)
    with pytest.raises(ModelError, match=message):
        _parse(data)
