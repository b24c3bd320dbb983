"""The mapping module: a global semantic map per env, integrated from the
world's scans, and the two egocentric crops the policy sees (paper, "Mapping").

``SemanticMap`` holds one code per cell (:mod:`~mosab.mapping.palette`);
``egocentric_crops`` turns it into heading-up RGB crops with the robot and the
previous prediction drawn on.
"""
from mosab.mapping.crops import COARSE, FINE, egocentric_crops
from mosab.mapping.palette import Code, Palette, code_of_class, lut_rgb, priority
from mosab.mapping.semantic_map import SemanticMap

__all__ = ["COARSE", "FINE", "Code", "Palette", "SemanticMap", "code_of_class", "egocentric_crops", "lut_rgb",
           "priority"]
