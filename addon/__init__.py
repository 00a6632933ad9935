"""The Blender side of Firmament: properties, handlers, rig and UI (operators live in ../operators)."""
