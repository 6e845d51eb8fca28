"""The SM's state rule on hand-made shapes: P if |x_1| <= delta_x; else PS if
|x_{i+1} - x_1| - |x_i - x_1| < 0 for some i = 2..N-2 (1-based), else CS."""
import numpy as np

from taichirod.classify import classify

DX = 5e-5
N = 30
s = np.linspace(0.0, 1.0, N)


def chain(x_of_s, dim=2):
    x = np.zeros((N, dim))
    x[:, 0] = x_of_s
    x[:, 1] = 14.0 * s
    return x


def test_pinned_bulge_is_P():
    # tip at x = 0 (within delta_x), a bulge between tip and clamp
    x = chain(np.sin(np.pi * s) * 3.0)
    x[0, 0] = 0.5 * DX
    assert classify(x[None], DX) == ["P"]


def test_slipped_with_inflection_is_PS():
    # the tip has moved and the horizontal distance from it first grows then shrinks
    x = chain(-0.5 * (1 - s) + 3.0 * np.sin(np.pi * s))
    assert classify(x[None], DX) == ["PS"]


def test_slipped_c_shape_is_CS():
    # the tip has slipped to x = -4 and the strip rises monotonically to the clamp at 0
    x = chain(-4.0 * (1 - s) ** 2)
    assert classify(x[None], DX) == ["CS"]


def test_batch_and_3d_use_horizontal_distance():
    # in 3D the tip displacement and the distances are horizontal (x, z)
    p = chain(np.sin(np.pi * s), dim=3)
    cs = chain(np.zeros(N), dim=3)
    cs[:, 2] = -4.0 * (1 - s) ** 2
    tiny = p.copy()
    tiny[0, 2] = 2 * DX                                    # a z slip beyond delta_x
    assert classify(np.stack([p, cs, tiny]), DX) == ["P", "CS", "PS"]
