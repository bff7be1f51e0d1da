"""Settings: defaults, GRASP_* env, flags override env, validation names the variable."""

from __future__ import annotations

import json

import pytest

from fuzzygrasp.service.runtime.settings import Settings, SettingsError, load_settings
from fuzzygrasp.service.transports.zenoh_server import build_config


def test_defaults_are_loopback():
    s = load_settings([], env={})
    assert (s.http_host, s.http_port) == ("127.0.0.1", 8000)
    assert s.effective_zenoh_mode == "peer"
    assert s.effective_zenoh_listen == ("tcp/127.0.0.1:7447",)
    assert s.zenoh_enabled and s.workers == 2 and s.auth_token == "" and s.max_body_bytes == 33554432
    assert s.replica_id and len(s.replica_id) == 8


def test_env_then_flags():
    env = {"GRASP_HTTP_PORT": "9000", "GRASP_WORKERS": "3", "GRASP_ZENOH_LISTEN": "tcp/127.0.0.1:1,tcp/127.0.0.1:2",
           "GRASP_REPLICA_ID": "env-id", "GRASP_ZENOH": "0", "GRASP_AUTH_TOKEN": "t"}
    s = load_settings([], env=env)
    assert s.http_port == 9000 and s.workers == 3 and s.replica_id == "env-id" and not s.zenoh_enabled
    assert s.zenoh_listen == ("tcp/127.0.0.1:1", "tcp/127.0.0.1:2") and s.auth_token == "t"
    s = load_settings(["--http-port", "9100", "--workers", "1", "--zenoh-listen", "", "--replica-id", "flag-id"], env=env)
    assert s.http_port == 9100 and s.workers == 1 and s.replica_id == "flag-id" and s.zenoh_listen == ()


@pytest.mark.parametrize("env,name", [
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
])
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
    s = load_settings(["--zenoh-config", str(f), "--zenoh-mode", "peer", "--zenoh-listen", "tcp/127.0.0.1:7002"], env={})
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
    from fuzzygrasp.service.transports.zenoh_server import worker_config

    s = Settings(zenoh_listen=("tcp/0.0.0.0:7447", "tcp/127.0.0.1:7448"), zenoh_connect=("tcp/10.0.0.9:7447",))
    conf = worker_config(s)
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/0.0.0.0:0", "tcp/127.0.0.1:0"]
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448", "tcp/10.0.0.9:7447"]
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    c = worker_config(Settings(zenoh_mode="client", zenoh_connect=("tcp/127.0.0.1:7447",)))
    assert json.loads(c.get_json("listen/endpoints")) == []
    assert json.loads(c.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]


def test_worker_config_keeps_a_config_files_mode_and_router():
    from pathlib import Path

    from fuzzygrasp.service.transports.zenoh_server import worker_config

    f = Path(__file__).resolve().parents[3] / "deploy" / "zenoh" / "service-client.json5"
    conf = worker_config(Settings(zenoh_config=str(f)))
    assert json.loads(conf.get_json("mode")) == "client"
    assert json.loads(conf.get_json("connect/endpoints")) == ["tls/zenoh-router:7447"]
    assert json.loads(conf.get_json("listen/endpoints")) == []
