"""The phantom's regions, one folder each: anatomy.py (the label volume), cases.toml (the
probe presets, the pad's words and the cases with their targets) and teaching/*.md. The
loader (husp.phantom.library) finds every folder here that holds a cases.toml."""
