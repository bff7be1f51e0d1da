"""Settings: defaults, GRASP_* env, flags override env, validation names the variable; one definition."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.service.runtime.settings import (
    Settings,
    SettingsError,
    build_parser,
    env_var,
    load_settings,
    opt_of,
    settings_table_markdown,
)
from fuzzygrasp.service.transports.zenoh_server import build_config

ROOT = Path(__file__).resolve().parents[3]


def test_defaults_are_loopback():
    s = load_settings([], env={})
    assert (s.http_host, s.http_port) == ("127.0.0.1", 8000)
    assert s.effective_zenoh_mode == "peer"
    assert s.effective_zenoh_listen == ("tcp/127.0.0.1:7447",)
    assert s.zenoh_enabled and s.workers == 2 and s.auth_token == "" and s.max_body_bytes == 33554432
    assert s.replica_id and len(s.replica_id) == 8


def test_env_then_flags():
    env = {
        "GRASP_HTTP_PORT": "9000",
        "GRASP_WORKERS": "3",
        "GRASP_ZENOH_LISTEN": "tcp/127.0.0.1:1,tcp/127.0.0.1:2",
        "GRASP_REPLICA_ID": "env-id",
        "GRASP_ZENOH": "0",
        "GRASP_AUTH_TOKEN": "t",
    }
    s = load_settings([], env=env)
    assert s.http_port == 9000 and s.workers == 3 and s.replica_id == "env-id" and not s.zenoh_enabled
    assert s.zenoh_listen == ("tcp/127.0.0.1:1", "tcp/127.0.0.1:2") and s.auth_token == "t"
    s = load_settings(
        ["--http-port", "9100", "--workers", "1", "--zenoh-listen", "", "--replica-id", "flag-id"], env=env
    )
    assert s.http_port == 9100 and s.workers == 1 and s.replica_id == "flag-id" and s.zenoh_listen == ()


@pytest.mark.parametrize(
    "env,name",
    [
        ({"GRASP_HTTP_PORT": "http"}, "GRASP_HTTP_PORT"),
        ({"GRASP_HTTP_PORT": "70000"}, "GRASP_HTTP_PORT"),
        ({"GRASP_WORKERS": "0"}, "GRASP_WORKERS"),
        ({"GRASP_ZENOH_MODE": "router"}, "GRASP_ZENOH_MODE"),
        ({"GRASP_ZENOH_LISTEN": "127.0.0.1:7447"}, "GRASP_ZENOH_LISTEN"),
        ({"GRASP_ZENOH_MODE": "client"}, "GRASP_ZENOH_CONNECT"),
        ({"GRASP_REPLICA_ID": "has/slash"}, "GRASP_REPLICA_ID"),
        ({"GRASP_LOG_LEVEL": "loud"}, "GRASP_LOG_LEVEL"),
        ({"GRASP_MAX_BODY_BYTES": "10"}, "GRASP_MAX_BODY_BYTES"),
        ({"GRASP_ZENOH": "maybe"}, "GRASP_ZENOH"),
        ({"GRASP_ZENOH_CONFIG": "/no/such/file.json5"}, "GRASP_ZENOH_CONFIG"),
        ({"GRASP_HTTP_HOST": "not a host"}, "GRASP_HTTP_HOST"),
    ],
)
def test_bad_values_name_the_variable(env, name):
    with pytest.raises(SettingsError) as ei:
        load_settings([], env=env)
    assert ei.value.name == name


def test_zenoh_config_is_explicit_and_multicast_off():
    s = Settings(zenoh_listen=("tcp/127.0.0.1:7999",), zenoh_connect=("tcp/127.0.0.1:7998",), replica_id="x")
    conf = build_config(s)
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:7999"]
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7998"]
    assert json.loads(conf.get_json("mode")) == "peer"


def test_zenoh_config_file_is_the_starting_point(tmp_path):
    f = tmp_path / "z.json5"
    f.write_text('{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7001"] }, listen: { endpoints: [] } }')
    s = load_settings(["--zenoh-config", str(f)], env={})
    conf = build_config(s)
    assert json.loads(conf.get_json("mode")) == "client"  # the file's, no flag given
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7001"]
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    s = load_settings(
        ["--zenoh-config", str(f), "--zenoh-mode", "peer", "--zenoh-listen", "tcp/127.0.0.1:7002"], env={}
    )
    conf = build_config(s)
    assert json.loads(conf.get_json("mode")) == "peer"
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:7002"]


def test_main_rejects_bad_flags_with_status_2(capsys):
    from fuzzygrasp.service.__main__ import main

    assert main(["--workers", "0"]) == 2
    assert "GRASP_WORKERS" in capsys.readouterr().err


def test_zenoh_direct_default_env_and_flags():
    assert load_settings([], env={}).zenoh_direct is True
    assert load_settings([], env={"GRASP_ZENOH_DIRECT": "0"}).zenoh_direct is False
    assert load_settings(["--zenoh-direct"], env={"GRASP_ZENOH_DIRECT": "0"}).zenoh_direct is True
    assert load_settings(["--no-zenoh-direct"], env={}).zenoh_direct is False
    with pytest.raises(SettingsError) as ei:
        load_settings([], env={"GRASP_ZENOH_DIRECT": "maybe"})
    assert ei.value.name == "GRASP_ZENOH_DIRECT"


def test_worker_config_listens_on_a_free_port_next_to_the_replica_and_connects_to_it():
    from fuzzygrasp.service.runtime.worker_zenoh import worker_config

    s = Settings(zenoh_listen=("tcp/0.0.0.0:7447", "tcp/127.0.0.1:7448"), zenoh_connect=("tcp/10.0.0.9:7447",))
    conf = worker_config(s)
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/0.0.0.0:0", "tcp/127.0.0.1:0"]
    assert json.loads(conf.get_json("connect/endpoints")) == [
        "tcp/127.0.0.1:7447",
        "tcp/127.0.0.1:7448",
        "tcp/10.0.0.9:7447",
    ]
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    c = worker_config(Settings(zenoh_mode="client", zenoh_connect=("tcp/127.0.0.1:7447",)))
    assert json.loads(c.get_json("listen/endpoints")) == []
    assert json.loads(c.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]


def test_worker_config_keeps_a_config_files_mode_and_router():
    from pathlib import Path

    from fuzzygrasp.service.runtime.worker_zenoh import worker_config

    f = Path(__file__).resolve().parents[3] / "deploy" / "zenoh" / "service-client.json5"
    conf = worker_config(Settings(zenoh_config=str(f)))
    assert json.loads(conf.get_json("mode")) == "client"
    assert json.loads(conf.get_json("connect/endpoints")) == ["tls/zenoh-router:7447"]
    assert json.loads(conf.get_json("listen/endpoints")) == []


# A valid, non-default value per setting, as an env var / flag takes it, and what it becomes.
SAMPLES = {
    "http_host": ("0.0.0.0", "0.0.0.0"),
    "http_port": ("8123", 8123),
    "zenoh_enabled": ("0", False),
    "zenoh_mode": ("client", "client"),
    "zenoh_listen": ("tcp/127.0.0.1:1,udp/[::1]:2", ("tcp/127.0.0.1:1", "udp/[::1]:2")),
    "zenoh_connect": ("tcp/127.0.0.1:3", ("tcp/127.0.0.1:3",)),
    "zenoh_config": (
        str(ROOT / "deploy" / "zenoh" / "service-client.json5"),
        str(ROOT / "deploy" / "zenoh" / "service-client.json5"),
    ),
    "zenoh_multicast": ("1", True),
    "workers": ("5", 5),
    "replica_id": ("r-1.x", "r-1.x"),
    "auth_token": ("tok", "tok"),
    "max_body_bytes": ("4096", 4096),
    "log_level": ("debug", "debug"),
    "log_format": ("kv", "kv"),
    "request_timeout_s": ("2.5", 2.5),
    "max_queue": ("7", 7),
    "shutdown_grace_s": ("3", 3.0),
    "event_loop": ("asyncio", "asyncio"),
    "zenoh_direct": ("0", False),
    "zenoh_shm_ref": ("0", False),
    "work_budget": ("0.5", 0.5),
    "worker_threads": ("3", 3),
}


def _flag_argv(name: str, raw: str, want: object) -> list[str]:
    """The command line that sets ``name`` to ``want``: its valued flag, or the switch that stores ``want``."""
    flags = opt_of(name).flags
    if isinstance(want, bool):
        return [next(f for f in flags if f.startswith("--no-") != want)]
    return [flags[0], raw]


def test_every_setting_has_a_sample_here():
    assert set(SAMPLES) == set(Settings.model_fields)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_each_setting_is_read_from_its_env_var_and_its_flag_wins(name):
    raw, value = SAMPLES[name]
    extra = {"GRASP_ZENOH_CONNECT": "tcp/127.0.0.1:9"} if name == "zenoh_mode" else {}
    assert getattr(load_settings([], env=extra), name) != value  # the sample is no default
    s = load_settings([], env={env_var(name): raw, **extra})
    assert getattr(s, name) == value and type(getattr(s, name)) is type(value)
    other = {"zenoh_mode": "peer", "zenoh_listen": "", "zenoh_config": "", "replica_id": "other"}.get(name)
    if other is None:
        default = Settings.model_fields[name].default
        other = (
            ("1" if default else "0")
            if isinstance(default, bool)
            else ",".join(default)
            if isinstance(default, tuple)
            else str(default)
        )
    s = load_settings(_flag_argv(name, raw, value), env={env_var(name): other, **extra})
    assert getattr(s, name) == value, (name, other)


def test_flags_override_env_for_each_switch_both_ways():
    assert load_settings(["--no-zenoh"], env={"GRASP_ZENOH": "1"}).zenoh_enabled is False
    assert load_settings(["--zenoh-multicast"], env={"GRASP_ZENOH_MULTICAST": "0"}).zenoh_multicast is True
    assert load_settings(["--no-zenoh-shm-ref"], env={"GRASP_ZENOH_SHM_REF": "1"}).zenoh_shm_ref is False
    assert load_settings(["--no-zenoh-direct"], env={"GRASP_ZENOH_DIRECT": "1"}).zenoh_direct is False
    s = load_settings(["--http-port", "0", "--zenoh-listen", ""], env={"GRASP_ZENOH_LISTEN": "tcp/127.0.0.1:5"})
    assert not s.http_enabled and s.zenoh_listen == () and s.effective_zenoh_listen == ()
    assert load_settings(["--auth-token", ""], env={"GRASP_AUTH_TOKEN": "t"}).auth_token == ""
    assert load_settings(["--work-budget", "2", "--worker-threads", "4"], env={}).work_budget == 2.0


def test_env_values_keep_their_old_spellings():
    env = {
        "GRASP_ZENOH": " Yes ",
        "GRASP_ZENOH_MULTICAST": "on",
        "GRASP_ZENOH_DIRECT": "",
        "GRASP_LOG_LEVEL": " WARNING ",
        "GRASP_HTTP_PORT": " 81 ",
        "GRASP_ZENOH_LISTEN": "",
        "GRASP_REPLICA_ID": " id1 ",
        "GRASP_AUTH_TOKEN": " t ",
    }
    s = load_settings([], env=env)
    assert (s.zenoh_enabled, s.zenoh_multicast, s.zenoh_direct) == (True, True, False)
    assert (s.log_level, s.http_port, s.zenoh_listen, s.replica_id, s.auth_token) == ("warning", 81, (), "id1", "t")
    assert load_settings([], env={"grasp_http_port": "1", "GRASP_OTHER": "x"}).http_port == 8000  # exact names only
    for env in (
        {"GRASP_HTTP_PORT": "8.0"},
        {"GRASP_ZENOH": "t"},
        {"GRASP_ZENOH_MODE": "Client"},
        {"GRASP_REQUEST_TIMEOUT_S": "nan"},
    ):
        with pytest.raises(SettingsError) as ei:
            load_settings([], env=env)
        assert ei.value.name == next(iter(env)) and "got" in ei.value.message


def test_a_bad_flag_value_names_the_variable_and_the_flag():
    with pytest.raises(SettingsError) as ei:
        load_settings(["--replica-id", "a/b"], env={})
    assert ei.value.name == "GRASP_REPLICA_ID" and ei.value.field == "replica_id"
    assert "--replica-id" in str(ei.value) and "[A-Za-z0-9_.-]" in str(ei.value)


@pytest.mark.parametrize("argv", [["--workers", "x"], ["--zenoh-mode", "router"], ["--log-level", "loud"], ["--bogus"]])
def test_a_malformed_flag_is_an_argparse_error_naming_it(argv, capsys):
    with pytest.raises(SystemExit) as ei:
        load_settings(argv, env={})
    assert ei.value.code == 2 and argv[0] in capsys.readouterr().err


def test_constructing_settings_reads_no_environment(monkeypatch):
    monkeypatch.setenv("GRASP_HTTP_PORT", "9999")
    assert Settings().http_port == 8000
    assert load_settings([]).http_port == 9999  # only load_settings reads os.environ


def test_settings_are_immutable_values_and_keep_the_token_out_of_repr():
    s = Settings(replica_id="r", auth_token="s3cret", zenoh_listen=["tcp/127.0.0.1:1"])
    assert s.zenoh_listen == ("tcp/127.0.0.1:1",) and isinstance(s.zenoh_listen, tuple)
    with pytest.raises(ValueError):
        s.workers = 3
    assert pickle.loads(pickle.dumps(s)) == s and hash(s) == hash(Settings(**s.__dict__))
    assert "s3cret" not in repr(s)
    with pytest.raises(TypeError):
        Settings(bogus=1)
    with pytest.raises(SettingsError) as ei:
        Settings(workers=65)
    assert ei.value.name == "GRASP_WORKERS" and ei.value.message.startswith("must be an integer 1..64")


endpoints = st.lists(
    st.builds(
        lambda proto, port: f"{proto}/127.0.0.1:{port}",
        st.sampled_from(["tcp", "udp", "tls", "quic", "ws"]),
        st.integers(0, 65535),
    ),
    max_size=5,
)


@given(endpoints, st.sampled_from([",", ", ", " , "]))
def test_an_endpoint_list_survives_its_comma_spelling(eps, sep):
    assert load_settings([], env={"GRASP_ZENOH_CONNECT": sep.join(eps)}).zenoh_connect == tuple(eps)
    assert load_settings(["--zenoh-listen", sep.join(eps)], env={}).zenoh_listen == tuple(eps)


def test_help_lists_every_flag_with_its_env_var_and_default():
    text = " ".join(build_parser().format_help().split())
    for name in Settings.model_fields:
        assert all(f in text for f in opt_of(name).flags), name
        assert f"[{env_var(name)}; default " in text, name
    assert text.count("; default ") == len(Settings.model_fields)


def test_the_markdown_table_has_one_row_per_setting_and_the_module_prints_it():
    table = settings_table_markdown()
    rows = table.strip().splitlines()[2:]
    assert [r.split("|")[1].strip(" `") for r in rows] == [env_var(n) for n in Settings.model_fields]
    out = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.service.runtime.settings", "--markdown"],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and out.stdout == table


def test_readme_holds_exactly_the_generated_table():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = "<!-- settings-table -->", "<!-- /settings-table -->"
    if start not in text or end not in text:
        pytest.skip(
            "README.md has no <!-- settings-table --> ... <!-- /settings-table --> markers yet: paste "
            "`python -m fuzzygrasp.service.runtime.settings --markdown` between them"
        )
    section = text.split(start, 1)[1].split(end, 1)[0]
    assert section.strip("\n") == settings_table_markdown().strip("\n"), (
        "README's settings table is stale: regenerate it with python -m fuzzygrasp.service.runtime.settings --markdown"
    )
