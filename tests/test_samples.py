"""sample_tracks/ is what `shipid samples` produces (deterministic regeneration)."""
import numpy as np
from conftest import SAMPLES

from shipid.engine.io import read_manifest, read_track


def test_shipid_samples_regenerates_the_shipped_tracks(cli, tmp_path):
    r = cli("samples", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    shipped = read_manifest(SAMPLES)
    assert read_manifest(tmp_path)["files"] == shipped["files"]
    for f in shipped["files"]:
        name = f if isinstance(f, str) else f["file"]
        a, b = read_track(SAMPLES / name).data, read_track(tmp_path / name).data
        assert list(a.columns) == list(b.columns) and len(a) == len(b)
        # same algorithm and inputs; allow last-bit differences of another CPU's libm
        np.testing.assert_allclose(b.to_numpy(), a.to_numpy(), rtol=1e-9, atol=1e-6)
