"""What hangs on a guess (issue 28): the physical and protocol parameters without a measured source, as data.

Each `Guess` names the setting of `TrialConfig` it is (a dotted path; the operator's spread is five ranges scaled
together), its source status, the one-line reason or source the model's provenance gives for it (urdf/README.md,
objects_ycb/README.md, the config dataclasses' docstrings), and the factors of its half and double levels.
`workbench ablate --variants guesses` runs every one at both levels against `full` on the same placements
(`workbench.learning.ablate.guess_changes`); `--variants guess:NAME` runs one. The guide's table
(docs/explanation/guesses.md) is `guess_table_markdown`'s output (tests/test_ablate.py checks it).

Statuses: "measured" (a measurement of the real hand or object), "cited" (a value copied from a named source),
"stated reason" (a modelling choice with the reason the provenance gives), "none" (neither). A guess's default is
read from the config given, never stored here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, Literal

from workbench.core.errors import ConfigError

GuessStatus = Literal["measured", "cited", "stated reason", "none"]
STATUSES: tuple[str, ...] = ("measured", "cited", "stated reason", "none")
#: The two levels every guess runs at.
LEVELS: tuple[str, ...] = ("half", "double")

#: Display units from the field names' unit suffixes (the longest suffix first): (suffix, unit, scale).
_UNITS: tuple[tuple[str, str, float], ...] = (
    ("_n_m_per_rad", "N m/rad", 1.0), ("_counts_per_n", "counts/N", 1.0), ("_counts_per_s", "counts/s", 1.0),
    ("_n_per_m", "N/m", 1.0), ("_counts", "counts", 1.0), ("_deg", "deg", 1.0), ("_m", "mm", 1000.0),
)


@dataclasses.dataclass(frozen=True)
class Guess:
    """One parameter without a measured source.

    Attributes:
        name: its name in `--variants guess:NAME` and in the collections' names (`guess_NAME_half`, ...).
        label: what it is, in words.
        path: the dotted path of the one setting it is in `TrialConfig` (`workbench.learning.ablate.with_setting`).
        fields: when the setting at `path` is a config dataclass, its numeric fields that the levels scale
            together (the operator's five ranges); empty when `path` is a number itself.
        status: the source status (`STATUSES`).
        source: the source or the stated reason, one line.
        half_factor, double_factor: the levels as factors of the default: 0.5 and 2 unless `note` says why not.
        note: why a level is not 0.5x or 2x of the default (a nearest valid value), or what else to know.
    """

    name: str
    label: str
    path: str
    status: GuessStatus
    source: str
    fields: tuple[str, ...] = ()
    half_factor: float = 0.5
    double_factor: float = 2.0
    note: str = ""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ConfigError(f"guess {self.name!r}: status {self.status!r}; expected one of {', '.join(STATUSES)}")
        if (self.half_factor, self.double_factor) != (0.5, 2.0) and not self.note:
            raise ConfigError(f"guess {self.name!r}: levels x{self.half_factor:g} and x{self.double_factor:g} "
                              "need a note saying why they are not x0.5 and x2")

    @property
    def leaves(self) -> tuple[str, ...]:
        """The dotted paths of the numbers the levels change."""
        return tuple(f"{self.path}.{f}" for f in self.fields) if self.fields else (self.path,)

    def factor(self, level: str) -> float:
        """The level's factor of the default ("half" or "double")."""
        if level not in LEVELS:
            raise ConfigError(f"guess level {level!r}: expected one of {', '.join(LEVELS)}")
        return self.half_factor if level == "half" else self.double_factor

    def scaled(self, value: Any, level: str) -> Any:
        """The setting at `path` at a level, from its current value (a number, or a config dataclass whose
        `fields` are scaled)."""
        k = self.factor(level)
        if not self.fields:
            return k * float(value)
        return dataclasses.replace(value, **{f: k * float(getattr(value, f)) for f in self.fields})

    def numbers(self, value: Any) -> dict[str, float]:
        """The setting's numbers, by leaf path (one for a plain number)."""
        if not self.fields:
            return {self.path: float(value)}
        return {f"{self.path}.{f}": float(getattr(value, f)) for f in self.fields}

    def describe(self, value: Any) -> str:
        """The setting's value with its units, e.g. "2.5 mm", or "lateral 6 mm, axial 6 mm, roll 20 deg, ..."."""
        parts = []
        for leaf, number in self.numbers(value).items():
            field = leaf.rsplit(".", 1)[-1]
            suffix, unit, scale = next((u for u in _UNITS if field.endswith(u[0])), ("", "", 1.0))
            text = f"{scale * number:.6g}" + (f" {unit}" if unit else "")
            if self.fields:  # several numbers: each named, e.g. "roll 20 deg"
                text = f"{field.removesuffix(suffix).removesuffix('_range')} {text}"
            parts.append(text)
        return ", ".join(parts)


#: The guessed parameters issue 28 names (the operator's placement range, the encoder noise, the tendon
#: stiffness, the cover spread, the taxel noise and drift, the contact stiffnesses that are stated reasons) and
#: the taxel model's other stated-reason imperfections and gain, by name.
GUESSES: dict[str, Guess] = {g.name: g for g in (
    Guess("operator_spread", "the operator's placement range (every range of the presentation)", "operator", "none",
          "no source and no stated reason: workbench.sim.presentation documents the distribution only",
          fields=("lateral_range_m", "axial_range_m", "roll_range_deg", "pitch_range_deg", "yaw_range_deg"),
          note="the five ranges scaled together; the axial offset is also bounded by the aperture left"),
    Guess("encoder_noise", "the hall-effect encoders' noise", "world.hand.encoder.noise_deg", "stated reason",
          "half a quantization step (0.35 deg), so that a still joint flickers between neighbouring codes; "
          "no published figure found (urdf/README.md)"),
    Guess("tendon_stiffness", "the elastic tendons' stiffness", "world.hand.tendon.stiffness_n_m_per_rad",
          "stated reason", "no published stiffness found; sized so that the squeeze's 0.20 N m gives the "
          "middle-phalanx joint 3.9 deg (urdf/README.md)",
          note="double: the explicit spring's k dt^2 / J_a is 0.5 at the 2 ms step, the default's 0.25 "
               "(TendonConfig.stability; the default hand diverged at a 2.1 ms step, 0.28): its ok rate says "
               "whether the spring held"),
    Guess("cover_spread", "the cover's blur of a point load", "world.tactile.cover_spread_m", "stated reason",
          "chosen so that the force estimate of 2 N pushes is 0.91-1.12 of the push over the pad; overlapping "
          "receptive fields are cited (Jamali et al. 2015), the value is not; the half-space spread: 1 mm"),
    Guess("taxel_noise", "the taxels' white noise", "world.tactile.noise_counts", "stated reason",
          "the 8-bit reading's least significant bit, of the order Schmitz et al. 2011 and Maiolino et al. 2013 "
          "characterise, not copied from them (urdf/README.md)",
          note="the touch threshold (2 counts, derived from this noise by the skin driver's rule) stays"),
    Guess("taxel_drift", "the taxels' baseline drift", "world.tactile.drift_counts_per_s", "stated reason",
          "about 1 count over a 6 s trial, of the order of the thermal drift Schmitz et al. 2011 and Maiolino "
          "et al. 2013 report, not copied from them (urdf/README.md)"),
    Guess("taxel_offset", "the taxels' residual baseline offset", "world.tactile.baseline_offset_counts",
          "stated reason", "the skin driver's residual after its baseline compensation, of the order of the noise "
          "(urdf/README.md)"),
    Guess("taxel_gain_spread", "the fingertips' gain spread", "world.tactile.gain_spread", "stated reason",
          "foam thickness and stiffness differ between fingertips (Jamali et al. 2015 report hysteresis); "
          "5 % itself has no source (urdf/README.md)"),
    Guess("taxel_gain", "the taxels' gain", "world.tactile.gain_counts_per_n", "stated reason",
          "the 6 N squeeze on the golf ball peaks at about 125 counts, below the 255 saturation "
          "(urdf/README.md)"),
    Guess("fingertip_stiffness", "the fingertip cover's contact stiffness", "world.hand.fingertip_stiffness_n_per_m",
          "stated reason", "the 2 mm silicone cover compresses about 0.25 mm under 2 N; in series with the "
          "object's (urdf/README.md)"),
    Guess("foam_densification", "the soft objects' densification strain", "world.softness.densification_strain",
          "none", "the densification is needed (measured: without it a fingertip sank through a 325 N/m "
          "sponge cube); the strain 0.25 has no stated reason (workbench.sim.world.SoftnessConfig)"),
)}


def parse_guess_names(names: Sequence[str] | None) -> tuple[str, ...]:
    """Guess names, checked (None: every one, in `GUESSES`'s order).

    Raises:
        ConfigError: a name that is not one of `GUESSES` (the message names it and lists them).
    """
    if names is None:
        return tuple(GUESSES)
    unknown = [n for n in names if n not in GUESSES]
    if unknown or not names:
        raise ConfigError(f"unknown guess {', '.join(map(repr, unknown)) or '(none named)'}; expected one of "
                          f"{', '.join(GUESSES)}")
    return tuple(dict.fromkeys(names))


def guess_entry(guess: Guess, config: Any) -> dict[str, Any]:
    """One row of the table for a config: the guess's setting at its default and at both levels.

    Returns:
        {"name", "label", "path", "leaves", "status", "source", "note", "default", "half", "double" (each the
        setting's numbers by leaf path), "default_text", "half_text", "double_text" (with units)}.
    """
    value = config
    for part in guess.path.split("."):
        value = getattr(value, part)
    out: dict[str, Any] = {"name": guess.name, "label": guess.label, "path": guess.path,
                           "leaves": list(guess.leaves), "status": guess.status, "source": guess.source,
                           "note": guess.note, "default": guess.numbers(value),
                           "default_text": guess.describe(value)}
    for level in LEVELS:
        scaled = guess.scaled(value, level)
        out[level], out[f"{level}_text"] = guess.numbers(scaled), guess.describe(scaled)
    return out


def guess_table(config: Any = None, names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """`guess_entry` of every guess named (None: all) for a `TrialConfig` (None: the default)."""
    if config is None:
        from workbench.protocol.trial import TrialConfig

        config = TrialConfig()
    return [guess_entry(GUESSES[n], config) for n in parse_guess_names(names)]


def guess_table_markdown(table: Sequence[Mapping[str, Any]] | None = None) -> str:
    """The guide's table (docs/explanation/guesses.md) of `guess_table` (None: the default config's)."""
    rows = ["| parameter | setting | default | status | source or stated reason | half | double |",
            "|---|---|---|---|---|---|---|"]
    for e in (guess_table() if table is None else table):
        source = e["source"] + (f"; {e['note']}" if e["note"] else "")
        rows.append(f"| `{e['name']}`: {e['label']} | `{e['path']}` | {e['default_text']} | {e['status']} | "
                    f"{source} | {e['half_text']} | {e['double_text']} |")
    return "\n".join(rows)
