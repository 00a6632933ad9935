"""Firmament's render engine: the RenderEngine, its pipeline passes and the GLSL shader loader.

`shaders` resolves the `#include`s of shaders_glsl/, builds GPUShaderCreateInfo objects from
Python resource tables, maps driver compile errors back to the original .glsl file and line, and
binds samplers and push constants in the order Blender 5.3 needs. Nothing registers here.
"""
