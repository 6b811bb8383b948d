"""The tick's table of addresses (twin.engine.tick.fill_table): what it stores for every field (address, shape,
row stride) and which layouts it accepts: C-contiguous arrays, or matrices of contiguous rows (MuJoCo's batch
arrays are views with a row stride of their own), a single row or a single column being contiguous whatever its
other stride."""

from types import SimpleNamespace

import numpy as np
import pytest
from numpy.lib.stride_tricks import as_strided

from twin.engine.tick import FIELD_KINDS, FIELD_SLOT, GROUP_FIELDS, TABLE_SIZE, fill_table


def _groups(replaced):
    """Every group with each field a small C-contiguous array of its kind (two per dimension), but ``replaced``
    ((group, field) -> array)."""
    groups = {}
    for group, fields in GROUP_FIELDS.items():
        values = {name: np.zeros((2,) * ndim, dtype=kind) for name, kind, ndim in fields}
        values.update({field: array for (g, field), array in replaced.items() if g == group})
        groups[group] = SimpleNamespace(**values)
    return groups


def _stored(groups, field, contiguous=False):
    table = np.zeros(TABLE_SIZE, dtype=np.int64)
    if contiguous:
        fill_table(table, groups, contiguous=True)
    else:
        fill_table(table, groups)  # the default: the batch engine's strided rows
    slot = FIELD_SLOT[field]
    return table[slot], tuple(table[slot + 1:slot + 4]), table[slot + 4]


def test_every_field_has_its_own_slots():
    slots = sorted(FIELD_SLOT.values())
    assert len(slots) == len(FIELD_KINDS) and len(set(slots)) == len(slots)
    assert all(b - a >= 5 for a, b in zip(slots, slots[1:])) and slots[-1] + 5 <= TABLE_SIZE


def test_a_matrix_of_strided_rows_is_stored_with_its_row_stride():
    base = np.arange(7.0 * 10).reshape(7, 10)
    view = base[:, 2:6]  # rows of 4 contiguous elements, 10 apart
    address, shape, stride = _stored(_groups({("chain", "values"): view}), ("chain", "values"))
    assert (address, shape[:2], stride) == (view.ctypes.data, (7, 4), 10)
    with pytest.raises(TypeError, match=r"^chain\.values of the tick must be a f8 array of 2 dimensions"):
        _stored(_groups({("chain", "values"): view}), ("chain", "values"), contiguous=True)
    with pytest.raises(TypeError, match=r"^chain\.values of the tick"):  # columns not contiguous
        _stored(_groups({("chain", "values"): base[:, ::2]}), ("chain", "values"))


def test_a_single_column_or_a_single_row_is_contiguous_whatever_its_other_stride():
    base = np.arange(30.0)
    column = as_strided(base, shape=(3, 1), strides=(5 * 8, 3))  # one element a row: its column stride is moot
    address, shape, stride = _stored(_groups({("law", "state"): column}), ("law", "state"))
    assert (address, shape[:2], stride) == (base.ctypes.data, (3, 1), 5)
    row = as_strided(base, shape=(1, 4), strides=(3, 8))  # one row: its row stride is moot
    address, shape, stride = _stored(_groups({("law", "state"): row}), ("law", "state"))
    assert (address, shape[:2], stride) == (base.ctypes.data, (1, 4), 4)


def test_a_field_of_another_kind_or_dimension_is_refused_in_one_line():
    for array in (np.zeros((2, 2), dtype=np.int64), np.zeros(4), np.zeros((2, 2, 2)), [[0.0, 0.0]]):
        with pytest.raises(TypeError, match=r"^law\.parameters of the tick must be a f8 array of 2 dimensions") as error:
            _stored(_groups({("law", "parameters"): array}), ("law", "parameters"))
        assert "\n" not in str(error.value)


def test_two_columns_apart_or_two_rows_a_fraction_of_an_element_apart_are_refused():
    """The layouts the tick cannot read are refused at their smallest: two columns that are not adjacent (the tick
    reads a row's elements one after the other), two rows whose stride is no whole number of elements."""
    base = np.arange(7.0 * 10).reshape(7, 10)
    with pytest.raises(TypeError, match=r"^chain\.values of the tick must be a f8 array of 2 dimensions"):
        _stored(_groups({("chain", "values"): base[:, 0:4:2]}), ("chain", "values"))  # columns 0 and 2
    flat = np.arange(30.0)
    for rows in (2, 3):
        half = as_strided(flat, shape=(rows, 1), strides=(12, 8))  # rows 1.5 elements apart
        with pytest.raises(TypeError, match=r"^law\.state of the tick must be a f8 array of 2 dimensions"):
            _stored(_groups({("law", "state"): half}), ("law", "state"))
    one = as_strided(flat, shape=(1, 1), strides=(12, 8))  # a single row: its stride is moot
    assert _stored(_groups({("law", "state"): one}), ("law", "state"))[1][:2] == (1, 1)
