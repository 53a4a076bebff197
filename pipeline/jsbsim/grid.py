"""The default Mach x altitude grids of ``margins aircraft from-jsbsim`` (no imports: the CLI's help prints them)."""

#: the default grids, per configuration: (mach, alt_ft)
#: (the F-16 of the jsbsim package trims from 2000 ft up: at sea level its initial condition is on the ground)
GRID = {"gear_up": ((0.4, 0.5, 0.6, 0.7), (3000.0, 8000.0, 13000.0, 18000.0)),
        "gear_down": ((0.3, 0.35, 0.4), (3000.0, 6000.0, 9000.0))}

__all__ = ["GRID"]
