import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """Runs the `snsgrasp` binary (SNSGRASP_BIN, else target/release/snsgrasp); returns (code, stdout, stderr)."""
    exe = os.environ.get("SNSGRASP_BIN") or str(REPO / "target" / "release" / "snsgrasp")
    if not Path(exe).exists():
        exe = shutil.which("snsgrasp")
    if not exe:
        if os.environ.get("SNSGRASP_REQUIRE_CLI"):
            pytest.fail(f"the snsgrasp binary is not at {os.environ.get('SNSGRASP_BIN')}")
        pytest.skip("the snsgrasp binary is not built (cargo build --release -p cli)")

    def run(*args):
        p = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        return p.returncode, p.stdout, p.stderr

    return run


def cli_error(stderr: str) -> str:
    """The message of the CLI's `error: ...` line."""
    lines = [l for l in stderr.splitlines() if l.startswith("error: ")]
    assert lines, stderr
    return lines[-1][len("error: "):]


def python_error(stderr: str) -> str:
    """The CLI's `error: ...` message in Python's terms (its flags named as
    the Python arguments), as the same refusal reads from Python."""
    from snsgrasp import _core

    return _core._python_terms(cli_error(stderr))
