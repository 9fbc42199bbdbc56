"""LIGGGHTS through its C library in a worker process."""

from __future__ import annotations

import numpy as np
import pytest
from fluidcase import FINE, THICKNESS, atoms, deck

from granuflow.engine.library import Library, decode_image
from granuflow.errors import EngineError

pytestmark = pytest.mark.engine
BOX = ((0.0, 0.01), (0.0, 0.01))


def test_commands_gather_scatter_and_run(tmp_path):
    x = np.array([[0.008, 0.005, 0.0045], [0.002, 0.005, 0.004], [0.005, 0.002, 0.0025]])
    a, n = atoms(x, *FINE)
    with Library(tmp_path) as lmp:
        lmp.commands(deck(BOX, gravity=False) + a + ["fix p all property/atom p vector no no no 0. 0.",
                                                      "fix integr all nve/sphere"])
        lmp.run(0)
        assert lmp.natoms() == 3 and lmp.get_global("dt") == 5e-6
        assert lmp.get_global("boxhi") == pytest.approx([0.01, 0.01, THICKNESS])
        st = lmp.gather(["id", "x", "radius", "rmass", "image"], fixes={"p": 2})
        assert st["id"].tolist() == [1, 2, 3] and np.allclose(st["x"], x)
        assert np.allclose(st["radius"], FINE[0] / 2) and np.all(decode_image(st["image"]) == 0)
        lmp.scatter_fix("p", np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]))
        lmp.scatter("v", np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
        lmp.run(200, pre=False, post=False)  # atom 1 crosses the periodic z face
        st = lmp.gather(["id", "x", "v", "image"], fixes={"p": 2})
        assert st["f_p"].tolist() == [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]
        assert st["x"][0, 2] == pytest.approx(0.0045 + 200 * 5e-6 * 1.0 - THICKNESS, abs=1e-12)
        assert decode_image(st["image"])[0].tolist() == [0, 0, 1]


def test_liggghts_error_surfaces_with_its_message(tmp_path):
    lmp = Library(tmp_path)
    try:
        with pytest.raises(EngineError, match=r"in `fix bad all no/such/style`: ERROR: Invalid fix style"):
            lmp.commands(deck(BOX) + ["fix bad all no/such/style"])
        assert not lmp.alive
        with pytest.raises(EngineError, match="not running"):
            lmp.command("run 1")
    finally:
        lmp.close()


def test_missing_library_is_an_engine_error(tmp_path):
    with pytest.raises(EngineError, match="cannot be loaded.*apt-get install -y libliggghts3"):
        Library(tmp_path, library="libno-such-liggghts.so.9")
