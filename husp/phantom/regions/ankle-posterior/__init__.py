"""The ankle-posterior region: anatomy.py, cases.toml, teaching/ (see husp.phantom.regions)."""
