"""The flight simulator (DESIGN.md §6): the project's stand-in for the paper's ELS and the aircraft.

What is simulated
-----------------
* The sampled-data closed loop of DESIGN.md §2 at the FCS rate, with the
  computation delay of any length and the continuous actuator and airframe
  propagated exactly (:mod:`.closed_loop`, :mod:`.frame_maps`).
* Vertical Dryden turbulence and the ISA (:mod:`pipeline.model.atmosphere`, a floor below:
  the aircraft's dynamic pressure uses the same ISA).
* Optional actuator rate / position limits (then an approximate sub-step loop is
  used; the linear path is exact).
* A "flight" aircraft that differs from the design table by a few percent in its
  physical derivatives (:mod:`.airframe`).
* Hand-flown pilot inputs (3-2-1-1, doublets, pulses, corrections, quiet trim:
  :mod:`.pilot`) and whole-flight logs with a truth sidecar (:mod:`.flight`,
  :mod:`.campaign`), Parquet per DESIGN.md §5.
* Generated campaigns of N flights inside the base campaign's envelope (:mod:`.plan`).

Settings are a :class:`SimConfig` (:mod:`.config`).  Nothing here plots.

Public API, re-exported from the modules that define it.
"""
from ..model.atmosphere import isa, true_airspeed_mps
from .airframe import flight_aircraft, physical_derivatives, short_period_from_derivatives
from .campaign import CAMPAIGN_FLIGHTS, load_campaign, write_campaign
from .closed_loop import simulate_closed_loop
from .config import SimConfig, sim_config_from
from .flight import flight_seed, simulate_flight
from .pilot import Manoeuvre, pilot_3211, pilot_corrections, pilot_doublet, pilot_pulse, quiet_trim
from .plan import Region, campaign_toml, envelope_regions, plan_campaign, write_campaign_file

__all__ = ["CAMPAIGN_FLIGHTS", "Manoeuvre", "Region", "SimConfig", "campaign_toml", "envelope_regions",
           "flight_aircraft", "flight_seed", "isa", "load_campaign", "physical_derivatives", "pilot_3211",
           "pilot_corrections", "pilot_doublet", "pilot_pulse", "plan_campaign", "quiet_trim",
           "short_period_from_derivatives", "sim_config_from", "simulate_closed_loop", "simulate_flight",
           "true_airspeed_mps", "write_campaign", "write_campaign_file"]
