"""The elbow-lateral region: anatomy.py, cases.toml, teaching/ (see husp.phantom.regions)."""
