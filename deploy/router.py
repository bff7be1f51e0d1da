"""A Zenoh router in one process for local runs and tests: ``python -m fuzzygrasp.deploy.router``.

The containers run zenohd from the official eclipse/zenoh image; PyPI ships no zenohd, so the
tests and ``grasp-scale-bench`` open a session in router mode from the Python bindings instead:
the same routing, access control and TLS code, minus zenohd's plugin loader (no REST plugin).

Decisions:
- ``--config`` starts from a zenoh json5 file (deploy/zenoh/router.json5); the flags override it.
- Whatever the file says, the config gets what zenohd's own command line forces on every config
  (admin space and plugin loading on), so the fixture runs the configuration the container runs.
- Multicast scouting is always off: every node names its router explicitly.
- ``--certs-dir`` rewrites the TLS file paths to ``DIR/{ca,router}.pem`` / ``DIR/router.key`` so the
  container config can be reused on a laptop; ``--usrpwd-dictionary`` does the same for the user file.
- It prints one line ``ready zid=<id> listen=<endpoints>`` on stdout once the listeners are open
  and runs until SIGTERM/SIGINT, then closes the session and exits 0.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import zenoh

# What zenohd's config_from_args sets on every config it loads (zenohd/src/main.rs).
ZENOHD_FORCED = {"adminspace/enabled": "true", "plugins_loading/enabled": "true"}


class RouterConfigError(ValueError):
    """A router flag or config file is unusable; the message names the flag and the fix."""


@dataclass(frozen=True)
class RouterOptions:
    """What the command line asked for; validated on construction."""

    listen: tuple[str, ...]
    config: Path | None = None
    certs_dir: Path | None = None
    usrpwd_dictionary: Path | None = None
    log_level: str = "warn"

    def __post_init__(self) -> None:
        for ep in self.listen:
            if "/" not in ep:
                raise RouterConfigError(f"--listen: {ep!r} is not a zenoh endpoint; use e.g. tcp/127.0.0.1:7447")
        if self.config is not None and not self.config.is_file():
            raise RouterConfigError(f"--config: {self.config} does not exist; point it at a json5 file")
        if self.certs_dir is not None:
            for name in ("ca.pem", "router.pem", "router.key"):
                if not (self.certs_dir / name).is_file():
                    raise RouterConfigError(
                        f"--certs-dir: {self.certs_dir / name} is missing; run deploy/zenoh/make-certs.sh {self.certs_dir}"
                    )
        if self.usrpwd_dictionary is not None and not self.usrpwd_dictionary.is_file():
            raise RouterConfigError(f"--usrpwd-dictionary: {self.usrpwd_dictionary} does not exist")


def build_config(opts: RouterOptions) -> zenoh.Config:
    """The zenoh.Config the router opens with (file first, then the flags on top)."""
    cfg = zenoh.Config.from_file(str(opts.config)) if opts.config else zenoh.Config()
    for key, value in ZENOHD_FORCED.items():
        cfg.insert_json5(key, value)
    cfg.insert_json5("mode", '"router"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if opts.listen:
        cfg.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
    if opts.certs_dir is not None:
        d = opts.certs_dir.resolve()
        cfg.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(d / "ca.pem")))
        cfg.insert_json5("transport/link/tls/listen_certificate", json.dumps(str(d / "router.pem")))
        cfg.insert_json5("transport/link/tls/listen_private_key", json.dumps(str(d / "router.key")))
    if opts.usrpwd_dictionary is not None:
        cfg.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(opts.usrpwd_dictionary.resolve())))
    return cfg


def parse_args(argv: list[str] | None = None) -> RouterOptions:
    p = argparse.ArgumentParser(prog="python -m fuzzygrasp.deploy.router", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--listen",
        action="append",
        default=[],
        help="endpoint to listen on (repeat or comma list); overrides the config file's",
    )
    p.add_argument("--config", type=Path, help="zenoh json5 config to start from (deploy/zenoh/router.json5)")
    p.add_argument("--certs-dir", type=Path, help="directory made by deploy/zenoh/make-certs.sh")
    p.add_argument("--usrpwd-dictionary", type=Path, help="file of user:password lines")
    p.add_argument("--log-level", default="warn", help="zenoh log level (error, warn, info, debug)")
    a = p.parse_args(argv)
    listen = tuple(ep.strip() for item in a.listen for ep in item.split(",") if ep.strip())
    if not listen and a.config is None:
        listen = ("tcp/127.0.0.1:7447",)
    return RouterOptions(
        listen=listen,
        config=a.config,
        certs_dir=a.certs_dir,
        usrpwd_dictionary=a.usrpwd_dictionary,
        log_level=a.log_level,
    )


def main(argv: list[str] | None = None) -> int:
    try:
        opts = parse_args(argv)
        cfg = build_config(opts)
    except RouterConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    zenoh.init_log_from_env_or(opts.log_level)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        session = zenoh.open(cfg)
    except zenoh.ZError as e:
        print(f"error: the router could not open its listeners: {e}", file=sys.stderr)
        return 1
    listen = json.loads(cfg.get_json("listen/endpoints"))
    print(f"ready zid={session.zid()} listen={','.join(map(str, listen))}", flush=True)
    try:
        while not stop.wait(0.2):
            pass
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
