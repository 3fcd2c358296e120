"""A virtual environment with FMPy and nothing of this project, as a notebook user has it (the
session's, conftest.fmpy_venv)."""
import os
import subprocess
from importlib.metadata import version
from pathlib import Path


def clean_environment() -> dict[str, str]:
    """This environment without what would point a venv's Python at this project's code."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")}


def make_fmpy_venv(folder: Path, base_python: str) -> Path:
    """A virtual environment of ``base_python`` with FMPy (this machine's version) and nothing
    of this project; its Python."""
    env = clean_environment()
    subprocess.run([base_python, "-m", "venv", str(folder)], check=True, env=env)
    python = folder / "bin" / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet", f"fmpy=={version('fmpy')}"], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    code = "import importlib.util as u; print([m for m in ('cosim', 'fmu_src', 'fmu_glue', 'pythonfmu') if u.find_spec(m)])"
    check = subprocess.run([str(python), "-c", code],
                           capture_output=True, text=True, cwd=folder, env=env)
    assert check.stdout.strip() == "[]", check  # nothing of ours, nor pythonfmu
    return python
