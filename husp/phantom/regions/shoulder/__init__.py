"""The shoulder region: anatomy.py, cases.toml, teaching/ (see husp.phantom.regions)."""
