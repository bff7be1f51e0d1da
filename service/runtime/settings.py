"""The one settings object of the service: each setting is defined once, as a field of :class:`Settings`.

A field holds the setting's type, default and validation (pydantic), its ``GRASP_*`` environment
variable (pydantic-settings: ``GRASP_`` + the field name, or the field's alias) and an :class:`Opt`
with its command-line flag(s), help line and the fix its error states. The ``grasp-service``
parser, ``--help`` and the README's settings table (``python -m fuzzygrasp.service.runtime.settings
--markdown``) are generated from those fields, so the four cannot drift.

Precedence (decided here): built-in defaults < ``GRASP_*`` environment variables < flags. Only
:func:`load_settings` reads the environment; ``Settings(**kw)`` is exactly its arguments plus the
defaults. Every value is validated once, at start-up; a bad value raises :class:`SettingsError`
naming the variable and the fix, so a misconfigured replica fails loudly instead of serving on the
wrong port. The parser is plain argparse built from the fields (pydantic-settings' own CLI cannot
spell ``--no-zenoh`` for ``GRASP_ZENOH`` or read ``--zenoh-listen ""`` as "no endpoints").

Defaults are loopback-only on purpose (robots sit on a private network, and a planner that accepts
frames from anywhere is an open door): HTTP binds 127.0.0.1:8000, Zenoh listens on
tcp/127.0.0.1:7447 in peer mode, multicast scouting stays off unless ``--zenoh-multicast`` /
``GRASP_ZENOH_MULTICAST=1``.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import re
import secrets
import sys
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    ValidationError,
    model_validator,
)
from pydantic_settings import (
    BaseSettings,
    EnvSettingsSource,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
)

__all__ = [
    "Opt",
    "Settings",
    "SettingsError",
    "build_parser",
    "env_var",
    "load_settings",
    "opt_of",
    "settings_table_markdown",
]

_ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/\S+$")
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off", "")


class SettingsError(ValueError):
    """A setting is invalid. ``name`` is the env var / flag; the message says the fix.

    ``field`` is the :class:`Settings` attribute concerned (None when the error is not about one).
    """

    def __init__(self, name: str, message: str, *, field: str | None = None) -> None:
        super().__init__(f"{name}: {message}")
        self.name = name
        self.message = message
        self.field = field


@dataclass(frozen=True)
class Opt:
    """How one setting shows outside Python: flags, help line, the fix a bad value's error states.

    A bool setting's flag stores False when it starts with ``--no-`` and True otherwise; two flags
    ``--x`` / ``--no-x`` are one on/off switch. ``default`` is the default as a person writes it
    (markdown), for a default whose Python value does not say it (None, "", a random value).
    """

    flags: tuple[str, ...]
    help: str
    fix: str
    default: str | None = None


def _bool(value: Any) -> Any:
    """The env spelling of a bool (0/1/true/false/yes/no/on/off, empty = false); other values pass on."""
    if isinstance(value, str):
        v = value.strip().lower()
        if v in _TRUE or v in _FALSE:
            return v in _TRUE
        raise ValueError("not a boolean")
    return value


def _comma_list(value: Any) -> Any:
    """``"a, b"`` -> ``("a", "b")``, ``""`` -> ``()``; a sequence passes on."""
    if isinstance(value, str):
        return tuple(p.strip() for p in value.split(",") if p.strip())
    return value


def _int(value: Any) -> Any:
    """An env/flag string as Python's ``int`` reads it (so ``"8.0"`` is no port); other values pass on."""
    return int(value) if isinstance(value, str) else value


def _float(value: Any) -> Any:
    return float(value) if isinstance(value, str) else value


def _lower(value: Any) -> Any:
    return value.strip().lower() if isinstance(value, str) else value


def _endpoint(value: str) -> str:
    if not _ENDPOINT_RE.match(value):
        raise ValueError("not a Zenoh endpoint")
    return value


def _ip_or_localhost(value: str) -> str:
    if value != "localhost":
        ipaddress.ip_address(value)  # ValueError when it is none
    return value


def _existing_file_or_empty(value: str) -> str:
    if value and not os.path.isfile(value):
        raise ValueError("no such file")
    return value


Bool = Annotated[bool, BeforeValidator(_bool)]
Int = Annotated[int, BeforeValidator(_int)]
Float = Annotated[float, BeforeValidator(_float)]
Endpoint = Annotated[str, AfterValidator(_endpoint)]
_ENDPOINTS_FIX = "must be a comma list of Zenoh endpoints such as tcp/127.0.0.1:7447 ('' = none)"


class Settings(BaseSettings):
    """Everything the service reads from its environment (see the module docstring).

    ``http_port`` 0 disables HTTP; ``zenoh_enabled`` False disables Zenoh. ``zenoh_listen`` /
    ``zenoh_connect`` are tuples of Zenoh endpoints (``zenoh_listen`` None = the default, or the
    config file's). ``zenoh_direct``: each planner worker opens its own Zenoh session and answers
    its own key (see :mod:`fuzzygrasp.service.transports.zenoh_server`); the replica keys stay on
    the I/O process either way. ``zenoh_shm_ref``: a worker also reads a request that a same-host
    SDK left in shared memory. ``request_timeout_s`` caps one request (queue + plan) that carries
    no deadline. ``work_budget`` scales the per-request planner work limits of
    :mod:`fuzzygrasp.service.request.limits`. ``worker_threads`` 0 = usable cores / ``workers``.
    """

    model_config = SettingsConfigDict(
        env_prefix="GRASP_",
        frozen=True,
        extra="forbid",
        enable_decoding=False,
        validate_by_name=True,
        validate_by_alias=True,
    )

    http_host: Annotated[
        str,
        AfterValidator(_ip_or_localhost),
        Opt(("--http-host",), "HTTP bind address", "must be an IP address or localhost, e.g. 127.0.0.1 or 0.0.0.0"),
    ] = "127.0.0.1"
    http_port: Annotated[
        Int,
        Field(ge=0, le=65535),
        Opt(("--http-port",), "HTTP port; 0 disables HTTP", "must be an integer 0..65535 (0 disables HTTP)"),
    ] = 8000
    zenoh_enabled: Annotated[
        Bool,
        Field(validation_alias="GRASP_ZENOH"),
        Opt(("--no-zenoh",), "serve over Zenoh (`--no-zenoh`: HTTP only)", "must be 0/1/true/false"),
    ] = True
    zenoh_mode: Annotated[
        Literal["peer", "client"] | None,
        Opt(
            ("--zenoh-mode",),
            "Zenoh mode; `client` needs `--zenoh-connect`",
            "must be 'peer' or 'client'",
            "`peer`, or the config file's",
        ),
    ] = None
    zenoh_listen: Annotated[
        tuple[Endpoint, ...] | None,
        BeforeValidator(_comma_list),
        Opt(
            ("--zenoh-listen",),
            "comma list of endpoints to listen on, `''` = none",
            _ENDPOINTS_FIX,
            "`tcp/127.0.0.1:7447`, or the config file's",
        ),
    ] = None
    zenoh_connect: Annotated[
        tuple[Endpoint, ...],
        BeforeValidator(_comma_list),
        Opt(("--zenoh-connect",), "comma list of endpoints/routers to connect to", _ENDPOINTS_FIX, "none"),
    ] = ()
    zenoh_config: Annotated[
        str,
        AfterValidator(_existing_file_or_empty),
        Opt(
            ("--zenoh-config",),
            "zenoh json5 config file to start from; the other Zenoh settings override it",
            "must be the path of an existing zenoh json5 file",
            "none",
        ),
    ] = ""
    zenoh_multicast: Annotated[Bool, Opt(("--zenoh-multicast",), "multicast scouting", "must be 0/1/true/false")] = (
        False
    )
    workers: Annotated[
        Int, Field(ge=1, le=64), Opt(("--workers",), "planner worker processes", "must be an integer 1..64")
    ] = 2
    replica_id: Annotated[
        str,
        BeforeValidator(lambda v: v or secrets.token_hex(4)),
        Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$"),
        Opt(
            ("--replica-id",),
            "replica id used in Zenoh keys",
            "must be 1-64 chars of [A-Za-z0-9_.-] (it is a key-expression chunk)",
            "random 8 hex chars",
        ),
    ] = ""
    auth_token: Annotated[
        str,
        Field(repr=False),
        Opt(
            ("--auth-token",),
            "bearer token required on HTTP; prefer the env var (flags show in ps)",
            "must be a string",
            "empty = off",
        ),
    ] = ""
    max_body_bytes: Annotated[
        Int,
        Field(ge=1024, le=1 << 30),
        Opt(("--max-body-bytes",), "request size cap", f"must be an integer 1024..{1 << 30} bytes"),
    ] = 33_554_432
    log_level: Annotated[
        Literal["debug", "info", "warning", "error", "critical"],
        BeforeValidator(_lower),
        Opt(("--log-level",), "log level", "must be one of debug, info, warning, error, critical"),
    ] = "info"
    log_format: Annotated[
        Literal["json", "kv"],
        BeforeValidator(_lower),
        Opt(("--log-format",), "log line format on stderr", "must be 'json' or 'kv'"),
    ] = "json"
    request_timeout_s: Annotated[
        Float,
        Field(gt=0, le=3600),
        Opt(
            ("--request-timeout-s",),
            "cap on one request (queue + plan) that carries no deadline",
            "must be in (0, 3600] seconds",
        ),
    ] = 30.0
    max_queue: Annotated[
        Int,
        Field(ge=1, le=100_000),
        Opt(
            ("--max-queue",),
            "requests waiting for a worker before new ones are refused",
            "must be an integer 1..100000",
        ),
    ] = 64
    shutdown_grace_s: Annotated[
        Float,
        Field(gt=0, le=3600),
        Opt(("--shutdown-grace-s",), "time in-flight requests get on shutdown", "must be in (0, 3600] seconds"),
    ] = 20.0
    event_loop: Annotated[
        Literal["auto", "asyncio", "uvloop"],
        BeforeValidator(_lower),
        Opt(("--event-loop",), "asyncio event loop; `auto` = uvloop when installed", "must be auto, asyncio or uvloop"),
    ] = "auto"
    zenoh_direct: Annotated[
        Bool,
        Opt(
            ("--zenoh-direct", "--no-zenoh-direct"),
            "each planner worker also answers Zenoh queries itself on `grasp/v1/replica/<id>/w<i>/plan`; "
            "off = only through the I/O process and the worker pool",
            "must be 0/1/true/false",
        ),
    ] = True
    zenoh_shm_ref: Annotated[
        Bool,
        Opt(
            ("--no-zenoh-shm-ref",),
            "workers read requests a same-host SDK left in shared memory (`--no-zenoh-shm-ref`: request bytes only)",
            "must be 0/1/true/false",
        ),
    ] = True
    work_budget: Annotated[
        Float,
        Field(ge=0.01, le=1000),
        Opt(
            ("--work-budget",),
            "scale of the per-request planner work limits, 1 = the documented ones",
            "must be in 0.01..1000 (1 = the documented limits)",
        ),
    ] = 1.0
    worker_threads: Annotated[
        Int,
        Field(ge=0, le=256),
        Opt(
            ("--worker-threads",),
            "threads of each worker's OpenCV/BLAS/OpenMP pools; 0 = usable cores / workers",
            "must be an integer 0..256 (0 = cores / workers)",
        ),
    ] = 0

    def __init__(self, **values: Any) -> None:
        try:
            super().__init__(**values)
        except ValidationError as exc:
            raise _settings_error(exc) from None

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """Only the constructor's arguments: the environment is read by :func:`load_settings` alone."""
        return (init_settings,)

    @model_validator(mode="after")
    def _client_mode_needs_a_router(self) -> Settings:
        if self.zenoh_enabled and self.zenoh_mode == "client" and not self.zenoh_connect and not self.zenoh_config:
            raise SettingsError(
                env_var("zenoh_connect"),
                "client mode needs a router to connect to, e.g. tcp/127.0.0.1:7447",
                field="zenoh_connect",
            )
        return self

    @property
    def http_enabled(self) -> bool:
        return self.http_port != 0

    @property
    def effective_zenoh_mode(self) -> str | None:
        """The mode to force: the flag/env value, else "peer" -- or the config file's when one is given."""
        if self.zenoh_mode is not None:
            return self.zenoh_mode
        return None if self.zenoh_config else "peer"

    @property
    def effective_zenoh_listen(self) -> tuple[str, ...] | None:
        """Endpoints to force: the flag/env value, else tcp/127.0.0.1:7447 -- or the config file's when one is given."""
        if self.zenoh_listen is not None:
            return self.zenoh_listen
        return None if self.zenoh_config else ("tcp/127.0.0.1:7447",)

    def endpoints_text(self, http_port: int | None = None) -> str:
        """A one-line human description of where this replica serves."""
        parts = []
        if self.http_enabled:
            parts.append(f"http=http://{self.http_host}:{http_port or self.http_port}")
        if self.zenoh_enabled:
            parts.append(f"zenoh_mode={self.effective_zenoh_mode or 'from-config'}")
            listen = self.effective_zenoh_listen
            parts.append(f"zenoh_listen={'from-config' if listen is None else (','.join(listen) or '-')}")
            if self.zenoh_connect:
                parts.append(f"zenoh_connect={','.join(self.zenoh_connect)}")
        return " ".join(parts)


def opt_of(name: str) -> Opt:
    """The :class:`Opt` of setting ``name`` (its flags, help line and fix)."""
    return next(m for m in Settings.model_fields[name].metadata if isinstance(m, Opt))


def env_var(name: str) -> str:
    """The environment variable of setting ``name``: its alias, else ``GRASP_`` + the name (pydantic-settings' rule)."""
    alias = Settings.model_fields[name].validation_alias
    return alias if isinstance(alias, str) else Settings.model_config["env_prefix"] + name.upper()


_FIELD_OF = {**{n: n for n in Settings.model_fields}, **{env_var(n): n for n in Settings.model_fields}}


def _settings_error(exc: ValidationError) -> Exception:
    """The first error of a validation as a :class:`SettingsError` naming the env var and the fix."""
    err = exc.errors(include_url=False)[0]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, SettingsError):
        return cause
    if err["type"] == "extra_forbidden":
        return TypeError(f"Settings() got an unexpected keyword argument {err['loc'][0]!r}")
    name = _FIELD_OF[str(err["loc"][0])]
    return SettingsError(env_var(name), f"{opt_of(name).fix}, got {err['input']!r}", field=name)


class _EnvSource(EnvSettingsSource):
    """pydantic-settings' env source over a given mapping: the exact ``GRASP_*`` names only, values stripped."""

    def __init__(self, env: Mapping[str, str]) -> None:
        self._env = env
        super().__init__(Settings)

    def _load_env_vars(self) -> Mapping[str, str | None]:  # the source's one hook for where variables come from
        names = {env_var(n) for n in Settings.model_fields}
        return {k.lower(): v.strip() for k, v in self._env.items() if k in names}


def _is_bool(name: str) -> bool:
    return Settings.model_fields[name].annotation is bool


def _flag_type(name: str) -> tuple[Any, tuple[str, ...] | None]:
    """argparse ``type`` and ``choices`` of a valued flag: int/float as such, a Literal as choices, the rest a string."""
    ann = Settings.model_fields[name].annotation
    if isinstance(ann, types.UnionType) or typing.get_origin(ann) is typing.Union:
        ann = next(a for a in typing.get_args(ann) if a is not type(None))
    if typing.get_origin(ann) is Literal:
        return str, typing.get_args(ann)
    return (ann if ann in (int, float) else str), None


def _default_md(name: str) -> str:
    """The default as the README writes it: the Opt's text, else the value in env-var spelling."""
    opt = opt_of(name)
    if opt.default is not None:
        return opt.default
    v = Settings.model_fields[name].default
    text = ("1" if v else "0") if isinstance(v, bool) else f"{v:g}" if isinstance(v, float) else str(v)
    return f"`{text}`"


def build_parser() -> argparse.ArgumentParser:
    """The ``grasp-service`` command line, generated from :class:`Settings` (each flag overrides its ``GRASP_*`` variable)."""
    p = argparse.ArgumentParser(
        prog="grasp-service",
        description="Grasp-planning service: HTTP (FastAPI) and Zenoh in one process. "
        "Precedence: defaults < GRASP_* environment variables < these flags.",
    )
    for name in Settings.model_fields:
        opt = opt_of(name)
        text = f"{opt.help} [{env_var(name)}; default {_default_md(name)}]".replace("`", "").replace("%", "%%")
        if _is_bool(name) and len(opt.flags) == 2:
            p.add_argument(opt.flags[0], dest=name, action=argparse.BooleanOptionalAction, help=text)
        elif _is_bool(name):
            p.add_argument(
                opt.flags[0], dest=name, action="store_const", const=not opt.flags[0].startswith("--no-"), help=text
            )
        else:
            kind, choices = _flag_type(name)
            p.add_argument(*opt.flags, dest=name, type=kind, choices=choices, help=text)
    return p


def load_settings(argv: Sequence[str] | None = None, env: Mapping[str, str] | None = None) -> Settings:
    """Defaults, then ``GRASP_*`` from ``env`` (default ``os.environ``), then flags from ``argv`` (None = no flags)."""
    from_env = {_FIELD_OF[k]: v for k, v in _EnvSource(os.environ if env is None else env)().items()}
    from_flags: dict[str, Any] = {}
    if argv is not None:
        from_flags = {k: v for k, v in vars(build_parser().parse_args(list(argv))).items() if v is not None}
    try:
        return Settings(**{**from_env, **from_flags})
    except SettingsError as exc:
        if exc.field not in from_flags:
            raise
        flag = opt_of(exc.field).flags[0]
        raise SettingsError(exc.name, f"{exc.message} (from {flag})", field=exc.field) from None


def settings_table_markdown() -> str:
    """The README's settings table: one row per setting, generated from :class:`Settings`."""
    rows = ["| env var | flag | default | meaning |", "|---|---|---|---|"]
    for name in Settings.model_fields:
        opt = opt_of(name)
        flags = " / ".join(f"`{f}`" for f in opt.flags)
        rows.append(f"| `{env_var(name)}` | {flags} | {_default_md(name)} | {opt.help.replace('|', '&#124;')} |")
    return "\n".join(rows) + "\n"


def _main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fuzzygrasp.service.runtime.settings",
        description="Print the settings of grasp-service, generated from the Settings class.",
    )
    ap.add_argument(
        "--markdown", action="store_true", help="the README's settings table (default: grasp-service --help)"
    )
    a = ap.parse_args(argv)
    sys.stdout.write(settings_table_markdown() if a.markdown else build_parser().format_help())
    return 0


if __name__ == "__main__":
    sys.exit(_main())
