from ._hexapod import Problem

__all__ = ["Problem"]
