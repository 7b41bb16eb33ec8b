"""Highlights clipped at the sensor's white on the bright part of a sheet only: the centres read alike
(braillecheck.dots.base_circle.clip_ceiling)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from braillecheck import scenes as SC
from braillecheck.dots.base_circle import CEILING_MIN, clip_ceiling


def _along_light(scene, res) -> tuple[float, float]:
    """(the slope of the dots' error along the light on their true position along it, the rms error mm), both
    after the rigid fit of scenes.evaluate."""
    t = pd.DataFrame(scene.truth["dots"])
    d = res.dots[res.dots["line"] >= 0]
    m = SC._match(d[["x_px", "y_px"]].to_numpy(), t[["x_px", "y_px"]].to_numpy(),
                  SC.MATCH_MM * t["scale_px_per_mm"].to_numpy())
    got = res.dot_plane.loc[d["dot_id"].to_numpy()[[i for i, _ in m]]].to_numpy()
    true = t[["x_mm", "y_mm"]].to_numpy()[[j for _, j in m]]
    r = SC._fit(got, true, similarity=False)
    u = np.array(scene.truth["light"][:2])
    u = u / np.linalg.norm(u)
    return float(np.polyfit(true @ u, r @ u, 1)[0]), float(np.sqrt(np.mean(np.sum(r ** 2, 1))))


def test_a_low_light_falling_off_across_the_sheet_gives_no_scale_along_it():
    """The nominal sheet under a 17 deg light that falls off 1.8:1 across it: the bumps' lit walls, twice their
    paper's brightness and more, clip at white on the bright part (0.56 % of the pixels) and not on the dim.
    Before the ceiling the lit side's edge read further out where the peak was cut lower: the centres leaned
    towards the light by 0.046 % of their distance along it (rms 0.0105 mm, an anisotropic scale the pitches'
    tolerances hide, a layout does not); now under 0.025 % and rms under 0.0085 mm."""
    scene = SC.render_condition(SC.NOMINAL.replace(name="low_gradient", light_elevation_deg=17.0, gradient=1.8),
                                seed=3)
    assert 0.002 < (scene.image >= 255).mean() < 0.02  # the highlights clip, not the paper
    res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
    ev = SC.evaluate(scene, res)
    assert ev["recall"] == 1.0 and ev["precision"] == 1.0 and ev["violations"] == 0
    slope, rms = _along_light(scene, res)
    assert abs(slope) < 2.5e-4, slope
    assert rms < 0.0085, rms


def test_the_ceiling_is_the_brightest_papers_clipping_level_and_none_on_white_paper():
    """White / paper - 1 at the clipped pixels, their low quantile (bright paper clips lower): 1 / 0.6 - 1 on a
    sheet whose paper runs from 0.3 to 0.6; None where nothing clips, or only paper within CEILING_MIN of white
    (a hot spot, an over-exposed scan: dots.clipped's case)."""
    rng = np.random.default_rng(1)
    paper = np.linspace(0.3, 0.6, 400)[None, :].repeat(100, 0)
    image = paper.copy()
    lit = rng.random(image.shape) < 0.05  # highlights 2.2 times their paper
    image[lit] = np.minimum(1.0, 2.2 * paper[lit])
    contrast = np.abs(image / paper - 1)
    assert abs(clip_ceiling(contrast, image) - (1 / 0.6 - 1)) < 0.03
    assert clip_ceiling(contrast, np.minimum(image, 0.99)) is None  # nothing clips
    near_white = np.full((100, 400), 1 / (1 + 0.5 * CEILING_MIN))
    hot = near_white.copy()
    hot[lit] = 1.0
    assert clip_ceiling(np.abs(hot / near_white - 1), hot) is None
    assert clip_ceiling(contrast, None) is None
