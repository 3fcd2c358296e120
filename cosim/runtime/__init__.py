"""What an FMU carries and runs, apart from the code that builds it (cosim.toolchain): the
libraries the host loads and the Python slave library behind them (``shim/``: their C sources, the
headers they include, their prebuilt binaries under ``shim/lib/<target>/``), and the Python files
that every FMU's resources hold beside the model (``fmi_logging.py``, Python's logging to the FMI
logger; ``fmi2_face.py``, a PythonFMU3 model as the slave library drives a slave).  Nothing here
imports the project: the FMUs run these files where the project is not installed."""
from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent
SHIM = HERE / "shim"  # the C of the libraries, and lib/<target>/ their prebuilt binaries
FMI_LOGGING = HERE / "fmi_logging.py"
FMI2_FACE = HERE / "fmi2_face.py"
BUNDLED_HOME = "python"  # a self-contained FMU's Python home, in binaries/<platform>/
