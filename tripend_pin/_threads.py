"""One BLAS thread for the design's small dense linear algebra.

The design solvers factor matrices of a few hundred rows (multiple-shooting Jacobians, their
SVDs and least-squares steps).  For those a second BLAS thread gains nothing, and when the
design runs in a process pool (one worker per core, the default) or beside other work,
threads that outnumber the cores make each factorisation 10 to 100 times slower (measured:
the SVD of a 120 x 126 Jacobian 2.5 ms with one thread, up to 0.3 s with two threads per
worker on two busy cores).  :func:`one_blas_thread` limits BLAS to one thread for the duration
of a call and restores the caller's setting afterwards (:mod:`threadpoolctl`); a decorated call
inside another one (a search calling designs) runs under the outer limit, without asking
threadpoolctl again (each limit costs a scan of the loaded libraries, about 0.3 ms).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["one_blas_thread"]

F = TypeVar("F", bound=Callable[..., Any])

_inside = threading.local()  # .active: a decorated call is running in this thread


def one_blas_thread(fn: F) -> F:
    """Decorate ``fn`` to run with one BLAS thread (the caller's limit is restored afterwards).

    Parameters
    ----------
    fn : callable

    Returns
    -------
    callable
        ``fn`` with the same signature and docstring.
    """
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if getattr(_inside, "active", False):  # already limited by the call around this one
            return fn(*args, **kwargs)
        _inside.active = True
        try:
            with threadpool_limits(limits=1, user_api="blas"):
                return fn(*args, **kwargs)
        finally:
            _inside.active = False

    return wrapper  # type: ignore[return-value]
