"""The table of guessed parameters (`workbench.learning.guesses`): each guess is one setting of `TrialConfig`, its
levels are half and double its default, and the guide's table is the code's."""

import re
from pathlib import Path

import pytest

from conftest import config_leaves
from workbench.core.errors import ConfigError
from workbench.learning.ablate import guess_changes, with_setting
from workbench.learning.guesses import (
    GUESSES,
    LEVELS,
    STATUSES,
    Guess,
    guess_table,
    guess_table_markdown,
    parse_guess_names,
)
from workbench.protocol.trial import TrialConfig

GUIDE_PAGE = Path(__file__).resolve().parent.parent / "docs" / "explanation" / "guesses.md"


def test_the_table_holds_the_parameters_issue_28_names_each_with_a_status_and_a_source():
    assert {"operator_spread", "encoder_noise", "tendon_stiffness", "cover_spread", "taxel_noise", "taxel_drift",
            "fingertip_stiffness"} <= set(GUESSES)
    base = config_leaves(TrialConfig())
    for name, guess in GUESSES.items():
        assert guess.name == name and guess.status in STATUSES and guess.source.strip(), name
        assert all(isinstance(base.get(leaf), float) for leaf in guess.leaves), (name, guess.leaves)
    # no value claims a source the provenance does not give: none of these is a measured or copied number
    assert {g.status for g in GUESSES.values()} <= {"stated reason", "none"}
    assert GUESSES["operator_spread"].status == "none"


def test_each_guess_level_changes_only_its_setting_by_half_or_double():
    base = TrialConfig()
    before = config_leaves(base)
    changes = guess_changes()
    assert [c.name for c in changes] == [f"guess_{n}_{level}" for n in GUESSES for level in LEVELS]
    for change in changes:
        guess = GUESSES[change.guess]
        after = config_leaves(change.config(base))
        changed = {k for k in before if before[k] != after[k]}
        assert changed == set(guess.leaves), (change.name, changed)
        factor = {"half": 0.5, "double": 2.0}[change.level]
        assert (guess.half_factor, guess.double_factor) == (0.5, 2.0) or guess.note, change.name
        for leaf in guess.leaves:
            assert after[leaf] == factor * before[leaf], (change.name, leaf, before[leaf], after[leaf])
    # the operator's spread: the five ranges together, the clearance and the informed switch untouched
    spread = GUESSES["operator_spread"].leaves
    assert {leaf.rsplit(".", 1)[1] for leaf in spread} == {"lateral_range_m", "axial_range_m", "roll_range_deg",
                                                            "pitch_range_deg", "yaw_range_deg"}
    # the levels are taken from the base given, not from the defaults
    stiff = with_setting(base, "world.hand.tendon.stiffness_n_m_per_rad", 4.0)
    half = next(c for c in changes if c.name == "guess_tendon_stiffness_half")
    assert half.config(stiff).world.hand.tendon.stiffness_n_m_per_rad == 2.0


def test_a_level_other_than_half_or_double_needs_its_reason_and_unknown_names_are_refused():
    with pytest.raises(ConfigError, match=r"levels x0.4 and x2 need a note"):
        Guess("x", "x", "world.tactile.noise_counts", "stated reason", "why", half_factor=0.4)
    with pytest.raises(ConfigError, match=r"status 'guessed'; expected one of measured, cited, stated reason, none"):
        Guess("x", "x", "world.tactile.noise_counts", "guessed", "why")
    with pytest.raises(ConfigError, match=r"unknown guess 'tendon_stifness'; expected one of operator_spread, "):
        parse_guess_names(["encoder_noise", "tendon_stifness"])
    with pytest.raises(ConfigError, match=r"unknown guess 'nope'"):
        guess_changes(["nope"])
    assert parse_guess_names(None) == tuple(GUESSES)


def test_the_table_reads_the_config_given_with_units():
    rows = {e["name"]: e for e in guess_table()}
    assert rows["cover_spread"]["default_text"] == "2.5 mm" and rows["cover_spread"]["half_text"] == "1.25 mm"
    assert rows["tendon_stiffness"]["double"] == {"world.hand.tendon.stiffness_n_m_per_rad": 6.0}
    assert rows["operator_spread"]["default_text"] == ("lateral 6 mm, axial 6 mm, roll 20 deg, pitch 10 deg, "
                                                        "yaw 15 deg")
    noisy = with_setting(TrialConfig(), "world.hand.encoder.noise_deg", 1.0)
    assert guess_table(noisy, ["encoder_noise"])[0]["double_text"] == "2 deg"


def test_the_guides_table_is_the_codes():
    """docs/explanation/guesses.md holds `guess_table_markdown()` as it is: a parameter added, removed or edited on
    one side only fails here."""
    text = GUIDE_PAGE.read_text(encoding="utf-8")
    tables = re.findall(r"^\| parameter \| setting \|.*?(?=\n(?!\|))", text, flags=re.MULTILINE | re.DOTALL)
    assert len(tables) == 1, "expected one table of the guessed parameters on the page"
    assert tables[0].strip() == guess_table_markdown(), "regenerate it: python -c 'from workbench.learning.guesses " \
                                                        "import guess_table_markdown; print(guess_table_markdown())'"
    assert "workbench ablate --variants guesses" in text
