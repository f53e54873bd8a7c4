"""The generated EDS (protocol/gen/beacon.eds) imports into the ``canopen`` library, and its
objects are exactly those of ringdot.canopen_objects (rd_od_find() comes from the same list)."""

from pathlib import Path

import canopen
import pytest
from ringdot import canopen_objects as co
from ringdot import registers

EDS = Path(__file__).resolve().parents[2] / "protocol/gen/beacon.eds"


@pytest.fixture(scope="module")
def od():
    return canopen.import_od(str(EDS), node_id=9)


def _entry(od, o):
    obj = od[o.index]
    if isinstance(obj, canopen.objectdictionary.ODVariable):
        assert o.subindex == 0
        return obj
    return obj[o.subindex]


def test_every_object_imports_with_its_type_and_access(od):
    for o in co.OBJECTS.values():
        v = _entry(od, o)
        assert v.data_type == o.datatype, o.ident
        assert v.access_type == o.access, o.ident
    indexes = {o.index for o in co.OBJECTS.values()}
    assert set(od.keys()) & set(range(0x1000, 0x6000)) == indexes


def test_identity_and_node_id_dependent_defaults(od):
    ident = od[0x1018]
    assert ident[1].default == co.VENDOR_ID
    assert ident[2].default == co.PRODUCT_CODE
    assert (
        ident[3].default
        == co.REVISION
        == (registers.FW_VERSION_MAJOR << 16) | registers.FW_VERSION_MINOR
    )
    assert od[0x1200][1].default == 0x600 + 9
    assert od[0x1200][2].default == 0x580 + 9
    assert od[0x1014].default == 0x80 + 9
    assert od[0x1017].default == co.HEARTBEAT_MS
    assert od[0x1008].default == co.DEVICE_NAME


def test_registers_map_to_objects_by_address(od):
    excluded = {"modbus_address", "baud", "parity"}
    for name, reg in registers.HOLDING.items():
        if name in excluded:
            assert name not in co.OBJECTS
            continue
        o = co.REGISTER_OBJECTS[name]
        assert o.index == co.HOLDING_BASE + reg.address
        assert o.size == 2 * reg.count
        if reg.access != "w":
            assert od[o.index].default == reg.default
    for name, reg in registers.INPUT.items():
        if name in co.REGISTER_OBJECTS:
            assert co.REGISTER_OBJECTS[name].index == co.INPUT_BASE + reg.address
            assert co.REGISTER_OBJECTS[name].access == "ro"
