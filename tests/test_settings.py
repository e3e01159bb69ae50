"""Settings files: every config field round-trips through TOML, bad files are refused naming the field, and a
file changes the trial (and is recorded in the dataset's manifest)."""

from __future__ import annotations

import dataclasses
import json
import tomllib
import typing

import pytest

from workbench.protocol import settings
from workbench.commands.cli import main
from workbench.data.dataset import collect, read_dataset
from workbench.core.errors import ConfigError
from workbench.protocol.trial import ProtocolConfig, TrialConfig
from workbench.sim.world import PhysicsConfig, WorldConfig


def leaf_paths(cls: type, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if isinstance(t, type) and dataclasses.is_dataclass(t):
            out += leaf_paths(t, f"{prefix}{f.name}.")
        else:
            out.append(prefix + f.name)
    return out


def lookup(table: dict, path: str):
    for part in path.split("."):
        table = table[part]
    return table


def test_defaults_print_as_valid_toml_covering_every_field_with_units(capsys):
    assert main(["config"]) == 0
    text = capsys.readouterr().out
    table = tomllib.loads(text)
    defaults = TrialConfig()
    for path in leaf_paths(TrialConfig):
        value = defaults
        for part in path.split("."):
            value = getattr(value, part)
        if value is None:
            assert f'# {path.rsplit(".", 1)[-1]} = "..."' in text  # TOML has no null: shown commented out
        else:
            assert lookup(table, path) == (list(value) if isinstance(value, tuple) else value), path
    assert "grip_init_n = 4.0  # N" in text and "time_step_s = 0.002  # s" in text
    assert "# the stabilization grip strength (N)" in text


@pytest.mark.parametrize("comments", [True, False])
def test_round_trip(tmp_path, comments):
    config = TrialConfig(
        world=WorldConfig(physics=PhysicsConfig(time_step_s=0.001, solver_iterations=30, friction_anchor=False)),
        protocol=ProtocolConfig(grip_init_n=2.5, squeeze_wait_s=1.0),
        stable_grasp_model="/some/where/gmm.json", catalog=str(tmp_path / "cat"),
    )
    for c in (TrialConfig(), config):
        path = tmp_path / "c.toml"
        path.write_text(settings.to_toml(c, comments=comments))
        assert settings.load(path) == c


@pytest.mark.parametrize(
    "text, message",
    [
        ("[protocol]\ngrip_init = 3.0\n", "unknown setting protocol.grip_init; ProtocolConfig takes: control_period_s"),
        ("[wrld.physics]\ntime_step_s = 0.001\n", "unknown setting wrld; TrialConfig takes: world, protocol"),
        ("[protocol]\ngrip_init_n = \"strong\"\n", "invalid setting protocol.grip_init_n='strong'; expected a number"),
        ("[world.physics]\nsolver_iterations = 2.5\n",
         "invalid setting world.physics.solver_iterations=2.5; expected an integer"),
        ("[world.physics]\nfriction_anchor = 1\n",
         "invalid setting world.physics.friction_anchor=1; expected true or false"),
        ("[protocol]\ngrip_init_n = -1.0\n", "invalid setting protocol.grip_init_n=-1.0; expected a finite value > 0"),
        ("[world.hand.motor]\nstall_torque_n_m = 0.0\n", "invalid setting world.hand.motor.stall_torque_n_m=0.0"),
        ("[protocol]\ngrip_squeeze_n = 1.0\n", "[protocol]: protocol.grip_squeeze_n=1.0 must be >= grip_init_n"),
        ("protocol = 3\n", "invalid setting protocol=3; expected a table of ProtocolConfig settings"),
        ("[world]\nphysics = 1\n", "invalid setting world.physics=1; expected a table of PhysicsConfig"),
        ("catalog = 7\n", "invalid setting catalog=7; expected a string"),
        ("[protocol\n", "not valid TOML"),
    ],
)
def test_bad_files_are_refused_naming_the_field(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        settings.load(path)
    assert str(info.value).startswith(f"--config {path}: ") and message in str(info.value)
    assert main(["trial", "--object", "plum", "--config", str(path)]) == 2
    assert message in capsys.readouterr().err
    assert main(["config", "--config", str(path)]) == 2


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found; expected a TOML file"):
        settings.load(tmp_path / "none.toml")


@pytest.mark.slow
def test_a_config_file_changes_the_trial_and_is_recorded(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text("[protocol]\nsqueeze_wait_s = 1.0\ngrip_squeeze_n = 4.5\n")
    runs = {}
    for name, extra in (("default", []), ("file", ["--config", str(path)])):
        assert main(["trial", "--object", "plum", "--condition", "benchmark", "--seed", "2", "--json", *extra]) == 0
        runs[name] = json.loads(capsys.readouterr().out)
    default, short = runs["default"], runs["file"]
    assert short["status"] == default["status"] == "ok"
    squeeze = {k: r["phase_end_s"]["squeeze"] - r["phase_end_s"]["stabilize"] for k, r in runs.items()}
    # ramp 0.3 s + wait + the 1 s tactile window
    assert squeeze["default"] == pytest.approx(4.3, abs=0.021) and squeeze["file"] == pytest.approx(2.3, abs=0.021)
    assert short["features"] != default["features"]
    out = tmp_path / "d.parquet"
    assert main(["collect", "--objects", "plum", "--trials", "1", "--conditions", "benchmark", "--out", str(out),
                 "--workers", "1", "--no-progress", "--config", str(path)]) == 0
    manifest = read_dataset(out).attrs["workbench"]
    assert manifest["config"]["protocol"]["squeeze_wait_s"] == 1.0
    assert manifest["config"]["protocol"]["grip_squeeze_n"] == 4.5
    frame = collect(objects="plum", trials=1, conditions="benchmark", out=out, workers=1, progress=False,
                    config=settings.load(path))  # the same settings: resumes, runs nothing
    assert len(frame) == 1


def test_the_committed_probe_configs_load_and_set_what_they_say():
    # docs/configs/ holds the step probes of docs/env.md: each keeps the ring and little fingers' lightest tendon
    # mode (0.308 J_a, docs/scripts/tendon_step_limits.py of commit dbd7cb9) at about half the explicit bound k dt^2/J + 2 c dt/J < 4
    from pathlib import Path

    configs = Path(__file__).resolve().parents[1] / "docs" / "configs"
    for name, step in (("step_4ms.toml", 0.004), ("step_5ms.toml", 0.005)):
        config = settings.load(configs / name)
        assert config.world.physics.time_step_s == step
        assert config.world.hand.tendon.armature_kg_m2 > TrialConfig().world.hand.tendon.armature_kg_m2
        spring, damper = config.world.hand.tendon.stability(step)
        assert 1.9 < (spring + 2 * damper) / 0.308 < 2.05, name
