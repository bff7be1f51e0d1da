"""The I/O process's modules and the worker's share only protocol modules: no import in either direction."""

from __future__ import annotations

import ast
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

RT, TR = "fuzzygrasp.service.runtime", "fuzzygrasp.service.transports"
IO_SIDE = {f"{RT}.pool", f"{TR}.zenoh_server"}
WORKER_SIDE = {f"{RT}.worker", f"{RT}.worker_zenoh"}
SHARED = {f"{RT}.protocol", f"{RT}.malloc", f"{TR}.zenoh_common"}
FORBIDDEN = {
    **{m: WORKER_SIDE for m in IO_SIDE},
    **{m: IO_SIDE for m in WORKER_SIDE},
    **{m: IO_SIDE | WORKER_SIDE for m in SHARED},
}


def _source(module: str) -> Path:
    spec = importlib.util.find_spec(module)
    assert spec is not None and spec.origin, module
    return Path(spec.origin)


def _imports(module: str) -> set[str]:
    """Every module ``module``'s source imports, at module level or inside a function, absolute names."""
    tree = ast.parse(_source(module).read_text(), filename=module)
    package = module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                )
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
    return names


@pytest.mark.parametrize("module", sorted(FORBIDDEN))
def test_no_module_imports_the_other_side_anywhere_in_its_source(module):
    bad = _imports(module) & FORBIDDEN[module]
    assert not bad, f"{module} imports {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(FORBIDDEN) + ["fuzzygrasp.service.request.handler"])
def test_each_module_imports_alone_in_a_fresh_interpreter_without_the_other_side(module):
    code = (
        f"import json, sys; import {module}; "
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith('fuzzygrasp.'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert module in loaded
    # the request handler runs inside a worker: it must not pull in the I/O process's modules either
    forbidden = FORBIDDEN.get(module, IO_SIDE)
    assert not loaded & forbidden, f"importing {module} loaded {sorted(loaded & forbidden)}"


def test_the_pool_spawns_the_worker_by_name():
    from fuzzygrasp.service.runtime import worker
    from fuzzygrasp.service.runtime.pool import WORKER_MAIN
    from fuzzygrasp.service.runtime.protocol import resolve

    assert resolve(WORKER_MAIN) is worker.main


def test_a_worker_unpickles_its_zenoh_settings_without_pydantic():
    """Workers get plain ZenohSettings, not the pydantic Settings class (~17 MB and ~0.4 s per worker)."""
    import pickle

    from fuzzygrasp.service.runtime import protocol
    from fuzzygrasp.service.runtime.settings import Settings
    from fuzzygrasp.service.transports.zenoh_common import ZenohSettings

    msg = protocol.encode(protocol.ServeDirect(ZenohSettings.of(Settings(replica_id="r1")), 1.0))
    blob = pickle.dumps(msg).hex()
    code = (
        "import pickle, sys\n"
        "from fuzzygrasp.service.runtime import protocol\n"
        f"m = protocol.decode(pickle.loads(bytes.fromhex({blob!r})))\n"
        "assert m.settings.replica_id == 'r1', m\n"
        "print(sorted(x for x in sys.modules if x.split('.')[0] in ('pydantic', 'pydantic_settings', 'fastapi')))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout
