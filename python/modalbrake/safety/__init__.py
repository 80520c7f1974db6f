"""Safety standards' measures of a stop: the ISO 10218-2 Annex B stopping tests
(:mod:`.annexb`, :mod:`.annexb_figures`) and the ISO/TS 15066 protective separation
distance of speed and separation monitoring (:mod:`.ssm`, the demo :mod:`.ssm_demo`)."""

from . import ssm

__all__ = ["ssm"]
