"""The ankle-lateral region: anatomy.py, cases.toml, teaching/ (see husp.phantom.regions)."""
