"""What the command imports (issue #17): numpy's submodules that scipy's array-API layer loads only by a star
import over numpy's ``__all__`` are deferred by the preload (lazy_scipy.NUMPY_DEFERRED), and a whole inspection
leaves them unloaded; used afterwards they load and work as numpy's own."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_an_inspection_runs_without_numpys_deferred_submodules(tmp_path):
    code = ("import json, sys\n"
            "from braillecheck import cli, lazy_scipy\n"
            "def leave(code):\n"
            "    import numpy\n"
            "    deferred = {m: type(sys.modules.get(m)).__name__ for m in lazy_scipy.NUMPY_DEFERRED}\n"
            "    numpy.testing.assert_allclose(1.0, 1.0 + 1e-12)\n"
            "    used = [type(sys.modules['numpy.testing']).__name__, numpy.polynomial.Polynomial([1, 2])(2.0),\n"
            "            numpy.char.upper('ab').item()]\n"
            "    print(json.dumps(dict(code=code, deferred=deferred, used=used)))\n"
            "    sys.stdout.flush()\n"
            "    import os\n"
            "    os._exit(0)\n"
            "cli._leave = leave\n"
            f"sys.argv = ['braillecheck', 'inspect', {str(REPO / 'sample_data' / 'sheet-clean.jpg')!r},\n"
            f"            '--px-per-mm', 'auto', '--out', {str(tmp_path / 'out')!r}]\n"
            "cli.run()\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got["code"] == 0, done.stderr
    assert (tmp_path / "out" / "sheet-clean" / "summary.json").is_file()
    assert set(got["deferred"]) >= {"numpy.testing", "numpy.f2py"}
    assert set(got["deferred"].values()) == {"_LazyModule"}, got["deferred"]  # none of them run by the inspection
    assert got["used"] == ["module", 5.0, "AB"]  # and each works when used
