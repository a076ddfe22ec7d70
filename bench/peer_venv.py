"""The bench scripts' virtual environments: create one beside the scripts on first use,
install the peer's packages (again if an earlier install was cut short), and re-run the
calling script inside it."""
import os
import subprocess
import sys


def ensure_venv(venv, packages, probe):
    """Re-executes the running script with `venv`'s Python, after creating `venv` and
    installing `packages` when `import probe` fails there. Returns at once inside `venv`."""
    py = os.path.join(venv, "bin", "python3")
    if os.path.abspath(sys.prefix) == os.path.abspath(venv):
        return
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", venv])
    if subprocess.call([py, "-c", f"import {probe}"], stderr=subprocess.DEVNULL) != 0:
        subprocess.check_call([py, "-m", "pip", "install", "-q"] + list(packages))
    os.execv(py, [py] + sys.argv)
