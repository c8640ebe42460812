import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data" / "kvlcc2_simman2008"
SAMPLES = ROOT / "sample_tracks"


def run_cli(*args, cwd=None, timeout=300):
    """Run `shipid ...` as a user would (a subprocess), return CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "shipid", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def cli():
    return run_cli
