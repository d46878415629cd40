"""PMVselect (rsfix.motion.pmvselect): the paper's vote over the windows' vectors."""

import numpy as np

from rsfix.motion.pmvselect import pmv_select


def test_pmvselect_paper_rule():
    v = np.array([[1.0, 0.0]] * 10 + [[1.0, 3.0], [1.0, -3.0], [0.1, 0.0], [9.0, 0.0], [1.2, 0.1], [0.8, -0.1]])
    g, kept = pmv_select(v)
    assert kept.sum() == 12 and not kept[10] and not kept[11] and not kept[12] and not kept[13]
    assert g.tolist() == [1.0, 0.0]


def test_pmvselect_wraparound_and_few():
    left = np.array([[-5.0, 0.01], [-5.0, -0.01], [-5.1, 0.0], [-4.9, 0.0], [-5.0, 0.02], [-5.0, -0.02]])
    g, kept = pmv_select(left)
    assert np.allclose(g, [-5.0, 0.0], atol=0.02) and kept.sum() == 2
    g, kept = pmv_select(np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert g.tolist() == [2.0, 3.0]
    g, kept = pmv_select(np.zeros((4, 2)), np.zeros(4, bool))
    assert g is None and not kept.any()
