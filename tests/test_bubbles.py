"""Bubble detection on synthetic snapshots (fem_tfm.bubbles): a void block inside a packed bed
is one bubble of the block's area and centre; the void region touching the top is the freeboard,
not a bubble; a block moved up between snapshots rises at the shift over the time."""
import numpy as np
import pytest

from fem_tfm.bubbles import find_bubbles, rise_velocities

NX, NY, H = 10, 20, 0.01


def grid(order):
    """Vertices and quadrilateral cells of an NX x NY grid of H-sized cells, in XDMF's cyclic or
    dolfinx's tensor-product vertex order, and the cell centres."""
    ix, iy = np.meshgrid(np.arange(NX + 1), np.arange(NY + 1), indexing="xy")
    x = np.column_stack([ix.ravel() * H, iy.ravel() * H, np.zeros(ix.size)])
    v = lambda i, j: j * (NX + 1) + i  # noqa: E731
    cells = np.array([[v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)] for j in range(NY) for i in range(NX)])
    if order == "tensor":
        cells = cells[:, [0, 1, 3, 2]]
    centres = np.array([[(i + 0.5) * H, (j + 0.5) * H] for j in range(NY) for i in range(NX)])
    return x, cells, centres


def bed(centres, block):
    """eps_s = 0.55 below y = 0.15, 0 above (freeboard), 0.05 in the block (x0, x1, y0, y1)."""
    eps = np.where(centres[:, 1] < 0.15, 0.55, 0.0)
    x0, x1, y0, y1 = block
    inside = (centres[:, 0] > x0) & (centres[:, 0] < x1) & (centres[:, 1] > y0) & (centres[:, 1] < y1)
    eps[inside] = 0.05
    return eps


@pytest.mark.parametrize("order", ["cyclic", "tensor"])
def test_a_void_block_in_the_bed_is_one_bubble_of_its_size(order):
    x, cells, centres = grid(order)
    found = find_bubbles(x, cells, bed(centres, (0.02, 0.06, 0.03, 0.07)), threshold=0.2)
    assert len(found) == 1
    b = found[0]
    assert b["cells"] == 16 and b["area"] == pytest.approx(16 * H * H, rel=1e-12)
    assert b["centroid"] == pytest.approx([0.04, 0.05], rel=1e-12)
    assert b["diameter"] == pytest.approx(np.sqrt(4 * 16 * H * H / np.pi), rel=1e-12)


def test_the_freeboard_and_a_bubble_erupting_into_it_are_not_bubbles():
    x, cells, centres = grid("cyclic")
    assert find_bubbles(x, cells, bed(centres, (0.02, 0.06, 0.11, 0.2)), threshold=0.2) == []
    two = bed(centres, (0.02, 0.04, 0.02, 0.04))
    two[(centres[:, 0] > 0.06) & (centres[:, 0] < 0.09) & (centres[:, 1] > 0.08) & (centres[:, 1] < 0.11)] = 0.1
    found = find_bubbles(x, cells, two, threshold=0.2)
    assert [b["cells"] for b in found] == [9, 4]          # largest first, diagonal cells not joined


def test_a_block_moved_up_rises_at_its_shift_over_the_time():
    x, cells, centres = grid("cyclic")
    series = [(t, find_bubbles(x, cells, bed(centres, (0.02, 0.06, y, y + 0.04)), threshold=0.2))
              for t, y in ((0.0, 0.02), (0.1, 0.03), (0.2, 0.05))]
    assert rise_velocities(series) == pytest.approx([0.1, 0.2], rel=1e-9)
    assert rise_velocities(series, lag=2) == pytest.approx([0.15], rel=1e-9)
