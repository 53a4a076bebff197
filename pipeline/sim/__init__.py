"""The flight simulator (DESIGN.md §6): the project's stand-in for the paper's ELS and the aircraft.

Public API, re-exported from the modules that define it.
"""
from .simulate import (CAMPAIGN_FLIGHTS, Manoeuvre, SimConfig, flight_aircraft, flight_seed, isa, load_campaign,
                       physical_derivatives, pilot_3211, pilot_corrections, pilot_doublet, pilot_pulse, quiet_trim,
                       short_period_from_derivatives, sim_config_from, simulate_closed_loop, simulate_flight,
                       true_airspeed_mps, write_campaign)

__all__ = ["CAMPAIGN_FLIGHTS", "Manoeuvre", "SimConfig", "flight_aircraft", "flight_seed", "isa", "load_campaign",
           "physical_derivatives", "pilot_3211", "pilot_corrections", "pilot_doublet", "pilot_pulse", "quiet_trim",
           "short_period_from_derivatives", "sim_config_from", "simulate_closed_loop", "simulate_flight",
           "true_airspeed_mps", "write_campaign"]
