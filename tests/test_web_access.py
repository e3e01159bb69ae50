"""The rules of a `workbench serve` on a shared machine, without a browser: who may bind where, the access
token, paths typed in the browser confined to the data directories, and the limits on trials and collections.
(The token gate itself, in a real browser: tests/test_web_browser.py; the soak: tests/test_web_soak.py.)
"""

from __future__ import annotations

import math

import pytest

from test_web_logic import FakeWorker, Log
from workbench.web import access, validation
from workbench.web.app import ServeConfig
from workbench.web.stage import TrialStage
from workbench.web.limits import ServeLimits
from workbench.core import paths
from workbench.commands.cli import main
from workbench.core.errors import AccessError, ConfigError, DatasetError, LimitError

# ============================================================================================ bind address


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.1.1", "::1", "[::1]", "localhost", "LOCALHOST "])
def test_loopback_hosts(host):
    assert access.is_loopback(host)
    access.check_bind(host, allow_remote=False)


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "", "192.168.1.20", "10.0.0.5", "lab-workstation", "fe80::1"])
def test_other_hosts_need_allow_remote(host):
    assert not access.is_loopback(host)
    with pytest.raises(AccessError, match=r"lets other machines reach the server; add --allow-remote"):
        access.check_bind(host, allow_remote=False)
    access.check_bind(host, allow_remote=True)


def test_reach_says_who_can_open_the_page():
    assert "this machine only" in access.reach("127.0.0.1", 8080)
    assert "SSH tunnel to port 8080" in access.reach("127.0.0.1", 8080)
    everyone = access.reach("0.0.0.0", 8080)
    assert "anyone who can reach this machine" in everyone and "TCP port 8080" in everyone
    assert access.reach("192.168.1.20", 9000) == "anyone who can reach 192.168.1.20 on TCP port 9000"


def test_page_url_carries_the_token():
    assert access.page_url("127.0.0.1", 8080) == "http://127.0.0.1:8080"
    assert access.page_url("0.0.0.0", 8080, "a" * 16) == "http://127.0.0.1:8080/?token=" + "a" * 16
    assert access.page_url("::1", 8080) == "http://[::1]:8080"


def test_serve_config_refuses_a_remote_host_without_permission_or_token():
    with pytest.raises(AccessError, match="add --allow-remote"):
        ServeConfig(host="0.0.0.0")
    with pytest.raises(ConfigError, match="needs an access token"):
        ServeConfig(host="0.0.0.0", allow_remote=True)
    config = ServeConfig(host="0.0.0.0", allow_remote=True, token=access.new_token())
    assert config.token is not None


def test_cli_refuses_a_remote_host_before_starting_anything(capsys):
    assert main(["serve", "--host", "0.0.0.0", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "workbench serve: error: --host '0.0.0.0' lets other machines reach the server; add --allow-remote" \
        in err


# =================================================================================================== token


def test_generated_tokens_are_long_url_safe_and_different():
    tokens = {access.new_token() for _ in range(20)}
    assert len(tokens) == 20
    assert all(access.TOKEN_PATTERN.fullmatch(t) and len(t) == 32 for t in tokens)


@pytest.mark.parametrize("token, problem", [
    ("short", "got 5 characters"),
    ("a" * 129, "got 129 characters"),
    ("has space in it!!", "with others among them"),
    ("semi;colon&amp=12345", "with others among them"),
])
def test_bad_tokens_refused(token, problem):
    with pytest.raises(AccessError, match="expected 16 to 128 characters") as info:
        access.check_token(token)
    assert problem in str(info.value)


def test_token_resolution_from_the_command_line():
    given = "abcdefghijklmnop"
    assert access.resolve_token(given=given, allow_remote=False, environ={}) == given
    assert access.resolve_token(given=None, allow_remote=False, environ={}) is None  # loopback, no token
    generated = access.resolve_token(given="", allow_remote=False, environ={})  # --token alone
    assert generated and access.TOKEN_PATTERN.fullmatch(generated)
    assert access.resolve_token(given=None, allow_remote=True, environ={})  # --allow-remote: always a token
    from_env = "fromTheEnvironment_1"
    assert access.resolve_token(given=None, allow_remote=True, environ={access.TOKEN_ENV: from_env}) == from_env
    assert access.resolve_token(given=given, allow_remote=True, environ={access.TOKEN_ENV: from_env}) == given
    with pytest.raises(AccessError):
        access.resolve_token(given="bad", allow_remote=False, environ={})


def test_token_comparison():
    token = access.new_token()
    assert access.token_matches(token, token)
    assert access.token_matches(f" {token}\n", token)  # pasted with white space
    assert not access.token_matches(None, token)
    assert not access.token_matches("", token)
    assert not access.token_matches(token[:-1], token)
    assert not access.token_matches(token + "x", token)


# ============================================================================================== data paths


def test_default_data_dirs_are_the_runs_directory_and_data(tmp_path):
    assert access.default_data_dirs(tmp_path / "runs") == (tmp_path / "runs", paths.DATA_DIR)
    config = ServeConfig(runs_dir=tmp_path / "runs")
    assert config.allowed_dirs() == (tmp_path / "runs", paths.DATA_DIR)
    assert ServeConfig(data_dirs=(tmp_path,)).allowed_dirs() == (tmp_path,)
    with pytest.raises(ConfigError, match="is not a directory"):
        ServeConfig(data_dirs=(tmp_path / "missing",))


@pytest.fixture
def data_tree(tmp_path):
    """data/ with a dataset, a sibling directory outside it with another, and links from inside to outside."""
    inside, outside = tmp_path / "data", tmp_path / "private"
    (inside / "runs").mkdir(parents=True)
    outside.mkdir()
    (inside / "runs" / "ok.parquet").write_bytes(b"")
    (outside / "secret.parquet").write_bytes(b"")
    (inside / "link.parquet").symlink_to(outside / "secret.parquet")
    (inside / "linkdir").symlink_to(outside)
    return inside, outside


def test_paths_inside_the_data_directory_are_accepted(data_tree):
    inside, _ = data_tree
    ok = inside / "runs" / "ok.parquet"
    assert validation.parse_dataset_path(str(ok), within=[inside]) == ok.resolve()
    assert validation.parse_dataset_path("runs/ok.parquet", base=inside, within=[inside]) == ok.resolve()
    assert validation.parse_dataset_path("runs/../runs/ok.parquet", base=inside, within=[inside]) == ok.resolve()


@pytest.mark.parametrize("typed", [
    "{outside}/secret.parquet",        # absolute, outside
    "../private/secret.parquet",       # relative, climbing out
    "runs/../../private/secret.parquet",
    "link.parquet",                    # a symlink inside pointing outside
    "linkdir/secret.parquet",          # through a linked directory
    "/etc/passwd",
    "{outside}/does-not-exist.parquet",  # refused for where it is, not for being missing
])
def test_paths_outside_the_data_directory_are_refused_by_the_rule(data_tree, typed):
    inside, outside = data_tree
    with pytest.raises(AccessError) as info:
        validation.parse_dataset_path(typed.format(outside=outside), base=inside, within=[inside])
    message = str(info.value)
    assert "is outside the server's data directories" in message
    assert f"'{inside.resolve()}'" in message and "--data-dir" in message
    assert "does not exist" not in message  # nothing said about files outside


def test_the_operators_own_dataset_is_allowed_outside(data_tree):
    inside, outside = data_tree
    secret = outside / "secret.parquet"
    assert validation.parse_dataset_path(str(secret), within=[inside], also=[secret]) == secret.resolve()


def test_missing_file_inside_is_reported_as_missing(data_tree):
    inside, _ = data_tree
    with pytest.raises(DatasetError, match="does not exist"):
        validation.parse_dataset_path("runs/nope.parquet", base=inside, within=[inside])


def test_confinement_without_roots_refuses_everything(tmp_path):
    with pytest.raises(AccessError, match=r"\(\(none\)\)"):
        access.confine(tmp_path / "x.parquet", [])


# ================================================================================================== limits


def test_limits_validated():
    with pytest.raises(ConfigError, match="max_queued_per_tab=0"):
        ServeLimits(max_queued_per_tab=0)
    with pytest.raises(ConfigError, match=r"max_queued=3; expected >= max_queued_per_tab=5"):
        ServeLimits(max_queued_per_tab=5, max_queued=3)
    with pytest.raises(ConfigError, match="max_collection_trials"):
        ServeLimits(max_collection_trials=1.5)  # type: ignore[arg-type]


def test_limit_messages_name_the_limit_and_its_flag():
    limits = ServeLimits(max_queued_per_tab=2, max_queued=3, max_collection_trials=100)
    limits.check_trial(mine=1, total=2)
    with pytest.raises(LimitError, match=r"this tab already has 2 trials waiting or running.*--max-queued-per-tab 2"):
        limits.check_trial(mine=2, total=2)
    with pytest.raises(LimitError, match=r"the server already has 3 trials .*--max-queued 3"):
        limits.check_trial(mine=0, total=3)
    limits.check_collection(objects=5, conditions=2, trials=10)
    with pytest.raises(LimitError) as info:
        limits.check_collection(objects=30, conditions=2, trials=20)
    assert str(info.value) == ("a collection started from the browser may have at most 100 trials on this server "
                               "(--max-collection-trials); this one has 30 objects x 2 conditions x 20 trials = 1200")
    text = limits.describe()
    assert "2 trials waiting or running per tab" in text and "3 for all tabs" in text
    assert "one collection at a time, of at most 100 trials" in text


def test_default_collection_limit_admits_the_papers_dataset():
    ServeLimits().check_collection(objects=30, conditions=2, trials=20)
    with pytest.raises(LimitError):
        ServeLimits().check_collection(objects=30, conditions=2, trials=21)


def test_stage_refuses_trials_over_the_limits():
    """Per tab and in all; a trial that finished, or a tab's requests dropped when it closed, free places."""
    log = Log()
    stage = TrialStage(FakeWorker(n=100, dt_s=0.02), log, display_hz=60,
                       limits=ServeLimits(max_queued_per_tab=2, max_queued=3))
    try:
        submit = lambda tab: stage.submit(object_key="apple", condition="benchmark", seed=0, client_id=tab,
                                          speed=1.0)  # noqa: E731 - 2 s of playback each: they stay queued
        submit(1)
        submit(1)
        with pytest.raises(LimitError, match="this tab already has 2"):
            submit(1)
        submit(2)
        with pytest.raises(LimitError, match="the server already has 3"):
            submit(3)
        assert len(stage.waiting()) + (stage.current is not None) == 3  # the refused ones were not queued
        assert stage.cancel_waiting(2) == 1
        submit(3)
    finally:
        stage.close()


def test_stage_without_limits_queues_freely():
    stage = TrialStage(FakeWorker(n=5), Log(), display_hz=60)
    try:
        for seed in range(40):
            stage.submit(object_key="apple", condition="benchmark", seed=seed, client_id=1, speed=math.inf)
    finally:
        stage.close()


@pytest.mark.slow
def test_app_refuses_a_collection_over_the_limit(tmp_path):
    from workbench.web.app import WorkbenchApp

    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path, limits=ServeLimits(max_collection_trials=4)))
    try:
        with pytest.raises(LimitError, match=r"at most 4 trials .* 1 objects x 1 condition x 5 trials = 5"):
            app.start_batch(objects=("apple",), trials=5, conditions=("benchmark",), seed=0, workers=1)
        assert app.batch is None and not any(tmp_path.iterdir())  # nothing started, nothing written
    finally:
        app.close()


def test_cli_limit_flags_reach_the_config(monkeypatch):
    import argparse

    from workbench.commands.serve import configure as configure_serve, shared_machine_settings

    parser = argparse.ArgumentParser()
    configure_serve(parser)
    monkeypatch.delenv(access.TOKEN_ENV, raising=False)
    args = parser.parse_args(["--max-queued-per-tab", "3", "--max-queued", "7", "--max-collection-trials", "50",
                              "--data-dir", str(paths.DATA_DIR), "--token"])
    settings = shared_machine_settings(args)
    assert settings["limits"] == ServeLimits(3, 7, 50)
    assert settings["data_dirs"] == (paths.DATA_DIR,)
    assert access.TOKEN_PATTERN.fullmatch(settings["token"])
    default = shared_machine_settings(parser.parse_args([]))
    assert default["token"] is None and default["data_dirs"] is None and default["limits"] == ServeLimits()
