"""``grasp-service`` / ``python -m fuzzygrasp.service``: HTTP and Zenoh in one process.

Defaults: HTTP on 127.0.0.1:8000, Zenoh peer listening on tcp/127.0.0.1:7447,
2 planner workers. Flags override ``GRASP_*`` env vars; ``--help`` lists every
setting with its variable and default (all from
:class:`fuzzygrasp.service.runtime.settings.Settings`). A bad setting exits 2.
Prints ``ready replica_id=... http=... zenoh_listen=...`` on stdout once
serving; logs are JSON lines on stderr. SIGTERM/SIGINT shut down gracefully.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    from fuzzygrasp.service.runtime.settings import SettingsError, load_settings

    try:
        settings = load_settings(sys.argv[1:] if argv is None else argv)
    except SettingsError as exc:
        print(f"grasp-service: {exc}", file=sys.stderr)
        return 2
    from fuzzygrasp.service.runtime.service import run_service

    return run_service(settings)


if __name__ == "__main__":
    sys.exit(main())
