"""Subprocess entry of one meshing run, so that a crash or hang of a peer is contained:

    python -m meccano.compare.worker MODULE OPTIONS_JSON INPUT.npz OUTPUT.npz

INPUT.npz holds ``vertices`` and ``faces``; OUTPUT.npz receives ``points``, ``tets`` and
``seconds``. On an exception the last line printed is ``error: <type>: <message>`` and the
exit code is 3."""
from __future__ import annotations

import importlib
import json
import sys
import traceback

import numpy as np


def main(argv) -> int:
    module, options, src, dst = argv
    try:
        data = np.load(src)
        points, tets, seconds = importlib.import_module(module).mesh(data["vertices"], data["faces"],
                                                                     **json.loads(options))
        with open(dst, "wb") as f:
            np.savez(f, points=points, tets=tets, seconds=np.float64(seconds))
    except BaseException as e:  # everything, SystemExit from a peer included, is this run's failure
        traceback.print_exc()
        msg = " ".join(str(e).split()) or "(no message)"
        print(f"error: {type(e).__name__}: {msg}", flush=True)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
