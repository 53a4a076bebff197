"""The flight simulator (DESIGN.md §6): the project's stand-in for the paper's ELS and the aircraft.

* :mod:`.config` -- the simulator's settings: :class:`SimConfig` and its ``[simulator]`` TOML table.
* :mod:`.airframe` -- the "flight" airframe: the design table's short period, a few percent off in its physics.
* :mod:`.frame_maps` -- exact per-frame propagators of the continuous actuator x airframe (the delay of any length).
* :mod:`.closed_loop` -- the sampled-data loop at the FCS rate with turbulence and sensor noise (exact when linear).
* :mod:`.pilot` -- hand-flown pilot inputs: the 3-2-1-1, doublets, pulses, small corrections and quiet trim.
* :mod:`.flight` -- a whole test flight: test blocks of hand-flown inputs, one log and its truth.
* :mod:`.campaign` -- the campaign file, and the flight logs (Parquet, DESIGN.md §5) with their truth sidecars.
* :mod:`.plan` -- generated campaigns of N flights inside the base campaign's envelope.
* :mod:`.cli` -- ``margins simulate``: the command line's side of the simulator.

The ISA and the vertical Dryden turbulence are :mod:`pipeline.model.atmosphere`'s (a floor below: the
aircraft's dynamic pressure uses the same ISA); actuator rate / position limits, when set, take an
approximate sub-step loop instead of the exact linear one.  Nothing here plots.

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
