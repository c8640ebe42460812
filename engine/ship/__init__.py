"""Ships: parameters (`params`), ship files and presets (`files`), Froude scaling (`scaling`),
empirical added-mass estimates from main particulars (`priors`)."""
from .files import available_ships, check_ship_for_tracks, load_ship, preset_toml, resolve_ship, ship_from_dict
from .params import HullMMG, Mass, Particulars, Propeller, Rudder, Ship
from .scaling import froude_scale

__all__ = ["Ship", "Particulars", "Mass", "Propeller", "Rudder", "HullMMG", "load_ship", "ship_from_dict",
           "available_ships", "preset_toml", "resolve_ship", "check_ship_for_tracks", "froude_scale"]
