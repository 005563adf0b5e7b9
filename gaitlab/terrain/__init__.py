"""Stepping-stone layouts (this package's namespace), their steppable regions
(`gaitlab.terrain.regions`, paper Sec. IV) and landing heights and tilts
(`gaitlab.terrain.heightmap`, Sec. VI). Host side: numpy and shapely."""

from gaitlab.terrain.layout import (
    EDGE_X_M,
    GENERATORS,
    MAX_TILT_RAD,
    PIT_FLOOR_Z_M,
    Layout,
    ditch,
    foothold_polygons,
    footholds_m,
    from_config,
    make_layout,
    merged_stones,
    rotation_matrix,
    stack_layouts,
    stone_field,
    stone_path,
    validate,
)

__all__ = [
    "EDGE_X_M",
    "GENERATORS",
    "MAX_TILT_RAD",
    "PIT_FLOOR_Z_M",
    "Layout",
    "ditch",
    "foothold_polygons",
    "footholds_m",
    "from_config",
    "make_layout",
    "merged_stones",
    "rotation_matrix",
    "stack_layouts",
    "stone_field",
    "stone_path",
    "validate",
]
