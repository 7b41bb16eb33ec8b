"""Cockled paper (many small bends, session 21): a flat sheet's height h = A sin(2 pi x / L + p) sin(2 pi y / L + q)
(scenes.Condition cockle_mm, cockle_period_mm; the phases from the seed) in the nominal calibrated camera view
(35 deg light), swept over A and L: recall, position rms and pitch p95 against the true sheet positions, false
violations, the verdict and whether the cockle is said, with the inspection's height field (lattice/cockle.py) and
without it (--no-field: the field never fitted, what the inspection did before session 21).

    python benchmarks/cockle.py [--amplitudes 0.2,0.4,0.6,0.8] [--periods 25,30,35] [--seeds 101] [--no-field]
"""
import argparse
import sys
import time

import numpy as np

from braillecheck import scenes as SC
from braillecheck.errors import BrailleCheckError
from braillecheck.lattice import cockle


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--amplitudes", default="0.2,0.4,0.6,0.8")
    ap.add_argument("--periods", default="25,30,35")
    ap.add_argument("--seeds", default="101")
    ap.add_argument("--no-field", action="store_true", help="never fit the height field (the inspection before)")
    a = ap.parse_args(argv)
    if a.no_field:
        cockle.COHERENCE = -1.0
    print(f"{'A mm':>5} {'L mm':>5} {'seed':>4} {'outcome':>8} {'recall':>6} {'rms mm':>7} {'p95 mm':>7} {'viol':>4} "
          f"{'pass':>5} {'field':>5} {'said':>4}  cpu s")
    for A in map(float, a.amplitudes.split(",")):
        for L in map(float, a.periods.split(",")):
            for seed in map(int, a.seeds.split(",")):
                sc = SC.render_condition(SC.NOMINAL.replace(name="cockle", cockle_mm=A, cockle_period_mm=L), seed=seed)
                t = time.process_time()
                try:
                    res = SC.inspector_for(sc).inspect(sc.image, name="sheet")
                except BrailleCheckError as exc:
                    said = "cockled" in str(exc)
                    print(f"{A:5.2f} {L:5.0f} {seed:4d} {'refused':>8} {'':>6} {'':>7} {'':>7} {'':>4} {'':>5} {'':>5} "
                          f"{'yes' if said else 'no':>4}  {time.process_time() - t:.1f}  {str(exc)[:90]}")
                    continue
                ev = SC.evaluate(sc, res)
                r, p = np.array(ev["resid"]), np.array(ev["pitch_err"])
                ck = (res.summary.get("surface") or {}).get("recto", {}).get("cockle") or {}
                said = any("cockled" in w for w in res.summary["warnings"])
                print(f"{A:5.2f} {L:5.0f} {seed:4d} {'ok':>8} {ev['recall']:6.3f} {np.sqrt((r ** 2).mean()):7.4f} "
                      f"{np.percentile(p, 95):7.4f} {ev['violations']:4d} {str(bool(res.summary.get('pass'))):>5} "
                      f"{'yes' if ck.get('found') else 'no':>5} {'yes' if said else 'no':>4}  "
                      f"{time.process_time() - t:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
