"""Type aliases shared by the :mod:`fem` modules (private).

``FloatArray`` is a float64 array of any shape; ``IntArray`` an array of platform
integers (indices); ``BoolArray`` a boolean mask; ``SparseMatrix`` the CSR float64
matrix every assembled operator is stored as (scipy-stubs makes the matrix classes
generic in their scalar type).  :func:`sparse_dot` is the typed sparse × dense product.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

FloatArray: TypeAlias = npt.NDArray[np.float64]
IntArray: TypeAlias = npt.NDArray[np.intp]
BoolArray: TypeAlias = npt.NDArray[np.bool_]
SparseMatrix: TypeAlias = "sp.csr_matrix[np.float64]"
#: A CSR or CSC float64 matrix (CSC is what the sparse factorisations take).
CompressedMatrix: TypeAlias = "sp.csr_matrix[np.float64] | sp.csc_matrix[np.float64]"


def sparse_dot(A: CompressedMatrix, x: FloatArray) -> FloatArray:
    """``A @ x`` of a sparse matrix and a dense vector or matrix, typed as the dense array it is.

    (scipy-stubs types the product of a sparse matrix with an array as "sparse or dense".)
    """
    y = A @ x
    assert isinstance(y, np.ndarray)
    return y
