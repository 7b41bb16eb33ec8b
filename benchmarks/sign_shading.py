"""The light's sign on one-kind sheets from a model fit of the dot's shading: measured, not used.

    python benchmarks/sign_shading.py [DSBI_FOLDER] [--seeds 101,102] [--sweep-seed 1] [--no-dsbi]

For Lambert shading seen from above, a pit lit from one side is the image of a bump lit from the
other (n.l is the same for h -> -h and l_xy -> -l_xy). What tells them apart is occlusion: a
bump's cast shadow falls on the paper beyond its base, a pit's rim shades its own floor. Both
hypotheses are rendered with synth's physics (:func:`braillecheck.synth._shade_dot`: a spherical
cap or dent, attached and cast shadows) and fitted to a sheet's median dot (the first template of
:func:`braillecheck.dots.templates.fit_templates`): base radius, height, the light's elevation, blur
and position free, gain in closed form; lit from the template's bright side for the bump, from its
dark side for the pit. score = ln(pit residual / bump residual): > 0 says bumps.

Printed per template of known kind: DSBI's train pages under ``--light top`` (both kinds, where 40
or more strong dots learned them), rendered sheets of synth's nominal condition seen from the
front (bumps) and the back (pits) at light elevations 15-60 deg and azimuths 0, 120, 250 deg, and
the capture matrix's one-kind conditions (auto light: the template is that of the dots taken for
bumps). Also each template's point symmetry (|T + T turned 180 deg| / |T - T turned|; first-order
shading, where bumps and pits look the same, is 0) and its darkest over its brightest contrast.
The inspection is stopped after the first template fit (no lattice).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from braillecheck.dots.sign_shading import shading_cue  # noqa: E402

# ----------------------------------------------------------------------------- the measurement

def point_symmetry(template: np.ndarray) -> float:
    turned = template[::-1, ::-1]
    return float(np.linalg.norm(template + turned) / max(np.linalg.norm(template - turned), 1e-12))


def dark_over_bright(template: np.ndarray) -> float:
    return float(-template.min() / max(template.max(), 1e-12))


class _Stop(Exception):
    pass


def first_templates(inspect) -> dict | None:
    """The first template fit of one inspection (templates, learned, light_unit), the run stopped there."""
    import braillecheck.dots.matched as matched

    original, got = matched.fit_templates, {}

    def wrapped(*args, **kw):
        fit = original(*args, **kw)
        if kw.get("previous") is None:
            got.update(templates=fit.templates, learned=dict(fit.learned), light_unit=kw.get("light_unit"))
            raise _Stop
        return fit

    matched.fit_templates = wrapped
    try:
        inspect()
    except _Stop:
        pass
    finally:
        matched.fit_templates = original
    return got if got.get("templates") is not None else None


def _row(source, name, kind, template, learned):
    c = shading_cue(template)
    return dict(source=source, name=name, kind=kind, learned=learned, score=c["score"],
                bump_residual=c["bump_residual"], pit_residual=c["pit_residual"],
                bump_elevation_deg=c["bump_elevation_deg"], bump_h_over_a=c["bump_height_over_radius"],
                pit_elevation_deg=c["pit_elevation_deg"], pit_h_over_a=c["pit_height_over_radius"],
                point_symmetry=round(point_symmetry(template), 3),
                dark_over_bright=round(dark_over_bright(template), 2))


def dsbi_rows(folder):
    from braillecheck.dots import DotOptions
    from braillecheck.pipeline import Inspector

    folder = Path(folder)
    names = [n.strip() for n in (folder / "train.txt").read_text().splitlines() if n.strip()]
    ins = Inspector(dpi=200.0, side="recto", dot_options=DotOptions(light="top", mode="embossed"))
    rows = []
    for n in names:
        got = first_templates(lambda n=n: ins.inspect(folder / n))
        if got is None:
            continue
        for sign, kind in ((1, "bump"), (-1, "pit")):  # light top: the recto's bumps respond > 0
            if got["learned"].get(sign, 0) >= 40:
                rows.append(_row("DSBI", Path(n).stem, kind, got["templates"][sign], got["learned"][sign]))
    return rows


def scene_rows(specs):
    from braillecheck import scenes as sc
    from braillecheck.dots import DotOptions

    rows = []
    for source, cond, seed in specs:
        scene = sc.render_condition(cond, seed=seed)
        ins = sc.inspector_for(scene, dot_options=DotOptions(light="auto"))
        got = first_templates(lambda ins=ins, scene=scene: ins.inspect(scene.image))
        if got is None:
            continue
        sign = 1 if got["learned"].get(1, 0) >= got["learned"].get(-1, 0) else -1  # the dots taken for bumps
        kind = "bump" if cond.face == "front" else "pit"
        rows.append(_row(source, f"{cond.name} seed {seed}", kind, got["templates"][sign], got["learned"][sign]))
    return rows


ONE_KIND = ("nominal", "back_face", "elevation_15", "light_az_90", "light_az_180", "light_az_250", "tilt_15",
            "k1_-0.4", "cut_by_edge", "handheld", "share_20", "hotspot", "defocus", "motion_blur", "noise_x4",
            "jpeg_70", "curl_150", "hard_uneven")


def main():
    import argparse

    import pandas as pd

    from braillecheck import scenes as sc

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared" / "datasets"
                                                     / "dsbi-train"))
    ap.add_argument("--seeds", default="101,102", help="seeds of the capture matrix's one-kind conditions")
    ap.add_argument("--sweep-seed", type=int, default=1, help="seed of the elevation and azimuth sweep")
    ap.add_argument("--no-dsbi", action="store_true")
    ap.add_argument("--csv", help="write the rows here")
    a = ap.parse_args()
    rows = [] if a.no_dsbi else dsbi_rows(a.folder)
    n = sc.condition_by_name("nominal")
    sweep = [(f"sweep el {el:g}", n.replace(name=f"{face} el {el:g} az {az:g}", face=face, light_elevation_deg=el,
                                            light_azimuth_deg=az), a.sweep_seed)
             for el in (15.0, 25.0, 35.0, 45.0, 60.0) for az in (0.0, 120.0, 250.0) for face in ("front", "back")]
    matrix = [("matrix", sc.condition_by_name(c), int(s)) for s in a.seeds.split(",") for c in ONE_KIND]
    rows += scene_rows(sweep + matrix)
    df = pd.DataFrame(rows)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_rows", 500)
    print(df.to_string(index=False))
    if a.csv:
        df.to_csv(a.csv, index=False)
    print("\nranges (score; point symmetry; dark over bright):")
    for (source, kind), g in df.groupby(["source", "kind"], sort=False):
        print(f"  {source:14s} {kind:4s} n={len(g):3d}  score {g.score.min():+.3f}..{g.score.max():+.3f}  "
              f"symmetry {g.point_symmetry.min():.2f}..{g.point_symmetry.max():.2f}  "
              f"dark/bright {g.dark_over_bright.min():.2f}..{g.dark_over_bright.max():.2f}")


if __name__ == "__main__":
    main()
