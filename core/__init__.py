"""Firmament's pure-numpy core: astronomy, weather model and files, and (later) sky, SH and probe maths.

Nothing in this package imports bpy, gpu, mathutils or bmesh; the Blender side converts
its data to plain numbers and arrays and calls in here. tests/core/test_purity.py proves it.
Modules import each other only relatively, so the package works both inside the extension
(``bl_ext.user_default.firmament.core``) and as a top-level ``core`` package in tests.
"""
