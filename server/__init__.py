"""shadeplay: a headless shading service (JSON scene in, PNG out)."""

__version__ = "0.1.0"
