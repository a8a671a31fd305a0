"""The body model of the 3D view (web/public/models/body.glb) and where each region's anatomy
lies on it: landmarks on the skin and the skin charts that wrap a region's flat phantom frame
onto the curved limb (docs/body-registration.md)."""
