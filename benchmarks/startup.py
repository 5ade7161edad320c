"""What a fresh process pays before it does any work: `import symcontrol` and `symcontrol --help`.

Each figure is the median wall time of ``--repeat`` fresh processes (interpreter
start included), beside a bare ``python -c pass`` for reference. The console
script is run through the interpreter that runs this script (a pyenv shim in
front of it would add its own start-up).

    python benchmarks/startup.py [--repeat 9]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path


def median_seconds(command: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=9)
    args = parser.parse_args()
    python = sys.executable
    script = Path(python).with_name("symcontrol")
    help_command = [str(script), "--help"] if script.exists() else [python, "-m", "symcontrol.app.cli", "--help"]
    figures = {
        "python_seconds": median_seconds([python, "-c", "pass"], args.repeat),
        "import_seconds": median_seconds([python, "-c", "import symcontrol"], args.repeat),
        "help_seconds": median_seconds(help_command, args.repeat),
        "import_numba_kernels_seconds": median_seconds([python, "-c", "import symcontrol.kernels.posts"], args.repeat),
    }
    print(json.dumps({k: round(v, 3) for k, v in figures.items()}))


if __name__ == "__main__":
    main()
