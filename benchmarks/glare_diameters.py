"""Diameters (measured - true) of the capture matrix's hotspot condition at several amplitudes and seeds, by the dots'
share of blinded edge rays (session 24). Usage: python benchmarks/glare_diameters.py 0.3,0.5,0.7,0.9,1.2 1,2,3"""
import sys
import time

import numpy as np
import pandas as pd

from braillecheck import scenes as SC
from braillecheck.dots.clipped import CLIPPED_SHARE_MIN

amps = [float(a) for a in sys.argv[1].split(",")]
seeds = [int(s) for s in sys.argv[2].split(",")]
rows = []
for amp in amps:
    for seed in seeds:
        t0 = time.process_time()
        scene = SC.render_condition(SC.condition_by_name("hotspot").replace(hotspot=amp), seed=seed)
        try:
            res = SC.inspector_for(scene).inspect(scene.image, name="sheet")
        except Exception as exc:
            print(f"amp {amp} seed {seed}: refused: {str(exc)[:120]}", flush=True)
            continue
        d, t, pairs, share = SC.matched_with_clipping(scene, res)
        m = res.measurements
        dm = m[m["kind"] == "dot_diameter"].set_index("id_a")
        nan = 0
        for i, j in pairs:
            if np.isfinite(d.loc[i, "diameter_mm"]):
                rows.append(dict(amp=amp, seed=seed, share=share[i],
                                 err=d.loc[i, "diameter_mm"] - t.loc[j, "diameter_mm"],
                                 U=dm.loc[d.loc[i, "dot_id"], "uncertainty_mm"]))
            else:
                nan += 1
        v = res.violations
        nd = int((v["kind"] == "dot_diameter").sum()) if len(v) else 0
        print(f"amp {amp} seed {seed}: {len(v)} violations ({nd} dot_diameter), {len(pairs)} matched of {len(t)}, "
              f"{nan} no diameter, {res.summary['detection'].get('clipped', {}).get('clipped_dots', 0)} clipped, "
              f"cpu {time.process_time() - t0:.1f} s", flush=True)
r = pd.DataFrame(rows)
print("| amp | dots | n | mean | sd | min | p1 | max | median U | within U |")
print("|---|---|---|---|---|---|---|---|---|---|")
for amp, ga in r.groupby("amp"):
    for name, g in (("share >= 0.8", ga[ga.share >= 0.8]),
                    ("clipped < 0.8", ga[(ga.share >= CLIPPED_SHARE_MIN) & (ga.share < 0.8)]),
                    ("not clipped", ga[ga.share < CLIPPED_SHARE_MIN])):
        if not len(g):
            continue
        e = g["err"].to_numpy()
        print(f"| {amp} | {name} | {len(g)} | {e.mean():+.4f} | {e.std():.4f} | {e.min():+.4f} | "
              f"{np.percentile(e, 1):+.4f} | {e.max():+.4f} | {g['U'].median():.4f} | "
              f"{(np.abs(e) <= g['U']).mean() * 100:.1f} % |")
