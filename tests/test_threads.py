"""One BLAS thread inside the design's calls, the caller's setting restored after (threadpoolctl's own report)."""

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from tripend_pin._threads import one_blas_thread


def _blas_threads():
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


@one_blas_thread
def _inner():
    return _blas_threads()


@one_blas_thread
def _outer():
    return _inner(), _blas_threads()


@one_blas_thread
def _fails():
    raise ValueError("boom")


def test_one_blas_thread_inside_nested_calls_and_the_callers_setting_after():
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        if not before:
            pytest.skip("no BLAS library loaded")
        inner, outer = _outer()
        assert inner == outer == [1] * len(before)
        assert _inner() == [1] * len(before)
        with pytest.raises(ValueError, match="boom"):
            _fails()
        assert _blas_threads() == before  # restored, also after an exception
        assert _inner() == [1] * len(before)  # and the next call limits again
