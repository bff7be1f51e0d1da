"""``python -m fuzzygrasp.deploy.router``, the local stand-in for zenohd: ready line, routing,
the settings zenohd forces, flag errors, clean stop."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from fuzzygrasp.deploy.router import RouterConfigError, RouterOptions, build_config
from fuzzygrasp.deploy.topology import ROOT, free_port, start_router


def _client(port: int) -> zenoh.Session:
    c = zenoh.Config.from_file(str(ROOT / "deploy" / "zenoh" / "dev-client.json5"))
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    return zenoh.open(c)


def test_router_routes_between_two_clients_and_stops_on_sigterm() -> None:
    proc, port = start_router()
    a = b = None
    try:
        assert proc.lines[0].startswith("ready zid=") and f"tcp/127.0.0.1:{port}" in proc.lines[0]
        a, b = _client(port), _client(port)
        q = a.declare_queryable("grasp/v1/plan", lambda query: query.reply(query.key_expr, "pong"))
        time.sleep(0.2)
        assert [r.ok.payload.to_string() for r in b.get("grasp/v1/plan", timeout=2) if r.ok] == ["pong"]
        q.undeclare()
        # the admin space is on, as zenohd has it (no config file here, so it is readable)
        zid = proc.lines[0].split()[1].removeprefix("zid=")
        assert [str(r.ok.key_expr) for r in b.get(f"@/{zid}/router", timeout=2) if r.ok] == [f"@/{zid}/router"]
    finally:
        for s in (a, b):
            if s is not None:
                s.close()
        assert proc.stop() == 0  # SIGTERM is a clean exit


def test_client_mode_without_router_fails_explicitly() -> None:
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{free_port()}"]))
    c.insert_json5("scouting/multicast/enabled", "false")
    with pytest.raises(zenoh.ZError):
        zenoh.open(c)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--config", "/nonexistent.json5"], "--config"),
        (["--listen", "127.0.0.1:7447"], "--listen"),
        (["--certs-dir", "/nonexistent"], "make-certs.sh"),
    ],
)
def test_bad_flags_exit_2_naming_the_flag(args: list[str], needle: str) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.deploy.router", *args], cwd=ROOT, capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 2 and needle in r.stderr, r.stderr


def test_build_config_rewrites_paths_and_forces_router_mode(certs_dir: Path) -> None:
    opts = RouterOptions(
        listen=("tls/127.0.0.1:1",), config=ROOT / "deploy" / "zenoh" / "router.json5", certs_dir=certs_dir
    )
    cfg = json.loads(str(build_config(opts)))
    assert cfg["mode"] == "router" and cfg["listen"]["endpoints"] == ["tls/127.0.0.1:1"]
    assert cfg["transport"]["link"]["tls"]["listen_private_key"] == str(certs_dir.resolve() / "router.key")
    assert cfg["scouting"]["multicast"]["enabled"] is False
    with pytest.raises(RouterConfigError, match="--usrpwd-dictionary"):
        RouterOptions(listen=(), usrpwd_dictionary=Path("/nonexistent"))


def test_build_config_applies_what_zenohd_forces(certs_dir: Path) -> None:
    """zenohd turns the admin space and plugin loading on for any config; so does the stand-in."""
    opts = RouterOptions(
        listen=("tls/127.0.0.1:1",), config=ROOT / "deploy" / "zenoh" / "router.json5", certs_dir=certs_dir
    )
    cfg = json.loads(str(build_config(opts)))
    assert cfg["adminspace"]["enabled"] is True and cfg["plugins_loading"]["enabled"] is True
    assert cfg["adminspace"]["permissions"] == {"read": False, "write": False}  # the file's, kept
    bare = json.loads(str(build_config(RouterOptions(listen=("tcp/127.0.0.1:1",)))))
    assert bare["adminspace"]["enabled"] is True and bare["plugins_loading"]["enabled"] is True


def test_make_certs_outputs_verify_and_stay_private(certs_dir: Path) -> None:
    names = {p.name for p in certs_dir.iterdir()}
    assert names == {f"{n}.{ext}" for n in ("ca", "router", "planner", "robot") for ext in ("pem", "key")}
    for n in ("router", "planner", "robot"):
        assert (certs_dir / f"{n}.key").stat().st_mode & 0o077 == 0, f"{n}.key must be owner-only"
        r = subprocess.run(
            ["openssl", "verify", "-CAfile", str(certs_dir / "ca.pem"), str(certs_dir / f"{n}.pem")],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert r.returncode == 0, r.stderr
    text = subprocess.run(
        ["openssl", "x509", "-in", str(certs_dir / "router.pem"), "-noout", "-subject", "-ext", "subjectAltName"],
        capture_output=True,
        text=True,
        timeout=30,
    ).stdout
    assert "CN = grasp-router" in text and "IP Address:127.0.0.1" in text and "DNS:zenoh-router" in text
    subj = subprocess.run(
        ["openssl", "x509", "-in", str(certs_dir / "planner.pem"), "-noout", "-subject"],
        capture_output=True,
        text=True,
        timeout=30,
    ).stdout
    assert "CN = grasp-planner" in subj
