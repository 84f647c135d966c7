"""soft_wetting.analysis.ridge_profile: the model profile at a scene's groups, and the error."""

from __future__ import annotations

import numpy as np
import pytest

from soft_wetting.analysis.ridge_profile import model_profile, profile_error
from soft_wetting.analytic import ridge
from soft_wetting.config import load_scene
from soft_wetting.config.scales import derived_groups


def test_profile_error_of_a_scaled_profile():
    # H = (1 + δ) H_model: rms(δ H_model)/max H_model = δ rms(H_model)/max H_model exactly.
    xi = np.linspace(-1.5, 1.5, 301)
    H_model = np.exp(-xi**2)
    expected = 0.04 * np.sqrt(np.mean(H_model**2)) / H_model.max()
    assert profile_error(1.04 * H_model, H_model) == pytest.approx(expected, rel=1e-12)
    assert profile_error(H_model, H_model) == 0.0


def test_model_profile_uses_the_scene_groups():
    g = derived_groups(load_scene(overrides=["forcing.speed_ratio=0.3"]))
    xi = np.linspace(-1.0, 1.0, 11)
    expected = ridge.profile(xi, 0.3, g.alpha_s, g.eps_over_ell, 1.0)
    assert np.array_equal(model_profile(xi, g), np.asarray(expected))
    # braking: the moving ridge differs from the static one
    static = derived_groups(load_scene(overrides=["forcing.speed_ratio=0.0"]))
    assert not np.allclose(model_profile(xi, static), expected)
