"""Bootstrap of the pinned RTAMT environment shared by the RTAMT scripts.

`ensure()` makes the calling script run inside `<repo>/.venv-rtamt` (gitignored) with the
packages of `scripts/requirements-rtamt.txt` installed: it creates the venv and installs
the pins on first use, then re-executes the script with the venv's interpreter. Inside the
venv it only checks that the pinned RTAMT version is the one imported.
"""

import os
import subprocess
import sys
import venv

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(REPO, ".venv-rtamt")
REQUIREMENTS = os.path.join(REPO, "scripts", "requirements-rtamt.txt")
RTAMT_VERSION = "0.4.10"


def _venv_python():
    return os.path.join(VENV, "bin", "python")


def _inside_venv():
    return os.path.realpath(sys.prefix) == os.path.realpath(VENV)


def ensure():
    """Re-exec the running script inside the pinned venv, creating it if needed."""
    if _inside_venv():
        from importlib.metadata import PackageNotFoundError, version

        try:
            found = version("rtamt")
        except PackageNotFoundError:
            found = "nothing"
        if found != RTAMT_VERSION:
            sys.exit(f"{VENV} has rtamt {found}, expected {RTAMT_VERSION}: delete the venv and rerun")
        return
    if sys.version_info >= (3, 13):
        sys.exit("rtamt's antlr4 4.7 runtime needs Python 3.8-3.12; run this script with such a python3")
    if not os.path.exists(_venv_python()):
        print(f"creating {VENV}", file=sys.stderr)
        venv.create(VENV, with_pip=True)
        subprocess.check_call([_venv_python(), "-m", "pip", "install", "--quiet", "-r", REQUIREMENTS])
    os.execv(_venv_python(), [_venv_python(), os.path.abspath(sys.argv[0]), *sys.argv[1:]])
