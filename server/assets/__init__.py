"""Uploaded and built-in assets: meshes, 2D images and cubemaps."""
