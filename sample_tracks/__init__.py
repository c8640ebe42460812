"""Package data: the KVLCC2 sample tracks shipped with shipid (CSV + sidecars + manifest.json).

Read them with ``shipid.sample_tracks_dir()``; regenerate with ``shipid samples --out DIR``."""
