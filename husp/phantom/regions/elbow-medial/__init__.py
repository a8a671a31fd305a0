"""The elbow-medial region: anatomy.py, cases.toml, teaching/ (see husp.phantom.regions)."""
