"""The scene's `fluid.capillary_form` reaches the fluid's coefficients (docs/coupled.md, "The
meniscus's pressure": the two forms load the wall differently on a mesh)."""

from __future__ import annotations

from soft_wetting.fluid.scene import coefficients_from_scene
from soft_wetting.testing.cases import tiny_scene


def test_the_scene_picks_the_capillary_form_and_an_explicit_one_wins():
    assert coefficients_from_scene(tiny_scene()).capillary_form == "potential"
    korteweg = tiny_scene("fluid.capillary_form=korteweg")
    assert coefficients_from_scene(korteweg).capillary_form == "korteweg"
    assert coefficients_from_scene(korteweg, "potential").capillary_form == "potential"
