"""The track writer refuses time stamps that do not increase strictly, and then writes nothing.

The reader rejects such files (tests/test_track.py); the writer must not produce them.  Expected:
InputError naming the file, the column t_s and the 1-based data row of the offending sample, for a
time going backwards and for a repeated time stamp, with neither the CSV nor its sidecar created
(and an existing pair left byte for byte as it was when overwrite=True).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.io import read_track, sidecar_path, write_track
from shipid.engine.track import Track, TrackMeta


def _track(t):
    t = np.asarray(t, float)
    n = t.size
    df = pd.DataFrame({C.T: t, C.X: 7.9 * np.arange(n), C.Y: np.zeros(n), C.PSI: np.zeros(n),
                       C.DELTA: np.zeros(n), C.N_PROP: np.full(n, 1.75)})
    return Track(df, TrackMeta(name="clock"))


# offending sample: 0-based index 3 -> data row 4 (the reader's numbering: header = line 1, row 1 = line 2)
@pytest.mark.parametrize("kind,t", [
    ("backwards", [0.0, 1.0, 2.0, 1.5, 4.0, 5.0]),
    ("duplicate", [0.0, 1.0, 2.0, 2.0, 4.0, 5.0]),
])
def test_write_track_refuses_non_increasing_time(tmp_path, kind, t):
    path = tmp_path / f"{kind}.csv"
    with pytest.raises(InputError) as ei:
        write_track(_track(t), path)
    msg = str(ei.value)
    assert path.name in msg and "t_s" in msg and "row 4" in msg, msg
    assert not path.exists() and not sidecar_path(path).exists()
    assert list(tmp_path.iterdir()) == []


def test_write_track_refuses_backwards_time_late_in_the_track(tmp_path):
    """The row number is that of the first offending sample, wherever it is (here data row 100)."""
    t = np.arange(200.0)
    t[99] = t[98] - 0.5
    path = tmp_path / "late.csv"
    with pytest.raises(InputError, match=r"late\.csv.*row 100\b"):
        write_track(_track(t), path)
    assert not path.exists() and not sidecar_path(path).exists()


def test_write_track_with_bad_time_leaves_existing_files_untouched(tmp_path):
    path = write_track(_track(np.arange(6.0)), tmp_path / "keep.csv")
    side = sidecar_path(path)
    before = path.read_bytes(), side.read_bytes()
    with pytest.raises(InputError, match=r"keep\.csv"):
        write_track(_track([0.0, 1.0, 1.0, 3.0, 4.0, 5.0]), path, overwrite=True)
    assert (path.read_bytes(), side.read_bytes()) == before
    assert read_track(path).data[C.T].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
