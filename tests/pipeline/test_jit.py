"""``cached_jit``: the kernels run without the GIL, whatever other options they pass."""

import numpy as np

import pipeline.frame_kernels
from pipeline.coach.dtw import _screen_kernel
from pipeline.jit import cached_jit


def test_kernels_release_the_gil_so_a_threads_refit_runs_beside_the_frame_loop():
    """The live worker's coach refits on a thread beside the frame loop; with the GIL held
    in its DTW kernels, a refit under load took 45 s instead of 15 s (one template added to
    the 132 defaults, the machine's two cores busy with two other processes)."""

    @cached_jit(fastmath=True)
    def total(values):
        out = 0.0
        for v in values:
            out += v
        return out

    assert total(np.arange(4.0)) == 6.0
    compiled = vars(pipeline.frame_kernels).values()
    kernels = [total, _screen_kernel, *(f for f in compiled if hasattr(f, "targetoptions"))]
    assert len(kernels) > 2
    for kernel in kernels:
        assert kernel.targetoptions["nogil"] is True, kernel
    assert total.targetoptions["fastmath"] is True  # the caller's options still apply
