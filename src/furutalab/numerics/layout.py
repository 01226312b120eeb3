"""Declared layouts of the flat float64 vectors the compiled kernels read (docs/compiled.md, "Packed vectors").

A kernel takes its parameters as one flat vector and integer offsets into it. Each such vector is declared once
as a :class:`Layout`: an ordered list of named fields with their sizes. The offsets follow from the sizes (so two
fields cannot overlap and no slot is left out), the modules that own a vector derive their module-level integer
constants from it (numba reads module-level ints as compile-time constants), and the Python builders fill the
vector with :meth:`Layout.pack`. A field may itself be a layout (a nested vector, such as the plant vector at the
head of the swing-up block's parameters); its fields are then reached by a dotted name, ``"plant.J_arm"``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab.errors import DimensionError, ParameterError

__all__ = ["Layout"]


@dataclass(frozen=True)
class Layout:
    """An ordered list of named fields of a flat float64 vector, each with its number of entries.

    Parameters
    ----------
    name : str
        What the vector is (used in error messages), e.g. ``"plant vector"``.
    fields : sequence of (str, int or Layout)
        Each field's name and its size in entries, or a layout nested at that place (its size is the nested
        layout's). Names are unique; sizes are integers >= 0 (a zero-size field marks a place, e.g. an optional
        part that is empty for this design).

    Raises
    ------
    ParameterError
        If a name repeats, is empty or contains a dot, or a size is not an integer >= 0.

    Examples
    --------
    >>> from furutalab.numerics.layout import Layout
    >>> lay = Layout("example", (("a", 1), ("b", 3), ("c", 1)))
    >>> lay.offset("b"), lay.size, lay.slice("b")
    (1, 5, slice(1, 4, None))
    >>> v = lay.pack({"a": 1.0, "b": [2.0, 3.0, 4.0], "c": 5.0})
    >>> v.tolist(), lay.unpack(v)["c"]
    ([1.0, 2.0, 3.0, 4.0, 5.0], 5.0)
    """

    name: str
    fields: tuple[tuple[str, int | Layout], ...]
    _offsets: dict[str, int] = field(init=False, repr=False, compare=False)
    _sizes: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "fields", tuple((str(n), s) for n, s in self.fields))
        offsets: dict[str, int] = {}
        sizes: dict[str, int] = {}
        at = 0
        for n, s in self.fields:
            if not n or "." in n or n in offsets:
                raise ParameterError(f"layout {self.name!r}: field names must be unique and dot-free, got {n!r}")
            size = s.size if isinstance(s, Layout) else s
            if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 0:
                raise ParameterError(f"layout {self.name!r}: field {n!r} must have an integer size >= 0, got {s!r}")
            offsets[n], sizes[n] = at, int(size)
            at += int(size)
        object.__setattr__(self, "_offsets", offsets)
        object.__setattr__(self, "_sizes", sizes)

    @property
    def size(self) -> int:
        """Number of entries of the whole vector."""
        return sum(self._sizes.values())

    @property
    def names(self) -> tuple[str, ...]:
        """The fields' names, in order."""
        return tuple(n for n, _ in self.fields)

    def _resolve(self, name: str) -> tuple[int, int]:
        head, _, rest = name.partition(".")
        if head not in self._offsets:
            raise ParameterError(f"layout {self.name!r} has no field {head!r}; its fields: {', '.join(self.names)}")
        sub = dict(self.fields)[head]
        if not rest:
            return self._offsets[head], self._sizes[head]
        if not isinstance(sub, Layout):
            raise ParameterError(f"field {head!r} of layout {self.name!r} is not a nested layout (asked {name!r})")
        o, s = sub._resolve(rest)
        return self._offsets[head] + o, s

    def offset(self, name: str) -> int:
        """Index of a field's first entry; nested fields by a dotted name (``"plant.J_arm"``).

        Parameters
        ----------
        name : str
            The field's name.

        Returns
        -------
        int
            The offset of the field in the vector.

        Raises
        ------
        ParameterError
            If there is no such field.
        """
        return self._resolve(name)[0]

    def offsets(self, *names: str) -> tuple[int, ...]:
        """:meth:`offset` of several fields at once (to derive module-level constants in one statement).

        Parameters
        ----------
        *names : str
            The fields' names.

        Returns
        -------
        tuple of int
            Their offsets, in the order asked.

        Examples
        --------
        >>> from furutalab.numerics.layout import Layout
        >>> Layout("v", (("a", 2), ("b", 1))).offsets("b", "a")
        (2, 0)
        """
        return tuple(self.offset(n) for n in names)

    def field_size(self, name: str) -> int:
        """Number of entries of a field (dotted names for nested fields).

        Parameters
        ----------
        name : str
            The field's name.

        Returns
        -------
        int
            Its size.
        """
        return self._resolve(name)[1]

    def slice(self, name: str) -> slice:
        """The slice of a field in the vector (dotted names for nested fields).

        Parameters
        ----------
        name : str
            The field's name.

        Returns
        -------
        slice
            ``slice(offset, offset + size)``.
        """
        o, s = self._resolve(name)
        return slice(o, o + s)

    def spans(self) -> list[tuple[str, int, int]]:
        """Every leaf field as ``(dotted name, start, stop)``, nested layouts expanded, in order.

        Returns
        -------
        list of (str, int, int)
            The fields tile ``[0, size)`` without gap or overlap (tested for every declared layout).

        Examples
        --------
        >>> from furutalab.numerics.layout import Layout
        >>> inner = Layout("inner", (("x", 1), ("y", 2)))
        >>> Layout("outer", (("head", 1), ("sub", inner))).spans()
        [('head', 0, 1), ('sub.x', 1, 2), ('sub.y', 2, 4)]
        """
        out: list[tuple[str, int, int]] = []
        for n, s in self.fields:
            o = self._offsets[n]
            if isinstance(s, Layout):
                out += [(f"{n}.{m}", o + a, o + b) for m, a, b in s.spans()]
            else:
                out.append((n, o, o + self._sizes[n]))
        return out

    def pack(self, values: Mapping[str, ArrayLike], *, fill: float | None = None) -> NDArray[np.float64]:
        """The vector with every field set from ``values`` (arrays flattened row-major).

        Parameters
        ----------
        values : mapping of str to array_like
            A value per field name (a nested layout's field takes an array of the nested size).
        fill : float, optional
            The value of fields missing from ``values``; without it every field must be given.

        Returns
        -------
        ndarray, shape (size,)
            The packed vector.

        Raises
        ------
        DimensionError
            If a field is missing (without ``fill``), unknown, or has the wrong number of entries.
        """
        missing = [n for n in self.names if n not in values] if fill is None else []
        extra = sorted(set(values) - set(self.names))
        if missing or extra:
            raise DimensionError(f"{self.name}: missing fields {missing}, unexpected {extra}")
        v = np.full(self.size, 0.0 if fill is None else float(fill))
        for n, a in values.items():
            arr = np.asarray(a, dtype=np.float64).ravel()
            if arr.size != self._sizes[n]:
                raise DimensionError(f"{self.name}: field {n!r} must have {self._sizes[n]} entries, got {arr.size}")
            v[self.slice(n)] = arr
        return v

    def unpack(self, vec: ArrayLike) -> dict[str, Any]:
        """Split a vector into its fields: a float for a one-entry field, else an array (a nested layout's too).

        Parameters
        ----------
        vec : array_like, shape (size,)
            A vector of this layout.

        Returns
        -------
        dict of str to float or ndarray
            The fields by name, in order.

        Raises
        ------
        DimensionError
            If ``vec`` does not have ``size`` entries.
        """
        v = np.asarray(vec, dtype=np.float64).ravel()
        if v.size != self.size:
            raise DimensionError(f"{self.name} must have {self.size} entries, got {v.size}")
        out: dict[str, Any] = {}
        for n, s in self.fields:
            part = v[self.slice(n)]
            out[n] = float(part[0]) if not isinstance(s, Layout) and part.size == 1 else part.copy()
        return out

    @classmethod
    def scalars(cls, name: str, names: Sequence[str]) -> Layout:
        """A layout of one-entry fields.

        Parameters
        ----------
        name : str
            What the vector is.
        names : sequence of str
            The fields' names, in order.

        Returns
        -------
        Layout
            Every field of size 1.

        Examples
        --------
        >>> from furutalab.numerics.layout import Layout
        >>> Layout.scalars("pair", ("a", "b")).offsets("a", "b")
        (0, 1)
        """
        return cls(name, tuple((n, 1) for n in names))
