"""The authoring studio's edit model (docs/authoring.md; the HTTP side is husp/server/author.py).

document.py the editable case as a JSON document and back to a Case; keyframes.py contours
drawn on some frames and interpolated across the frames between; session.py one case being
edited: operations, undo/redo, validation with the case loader's own messages; store.py the
atomic, versioned save into a library folder.
"""
