"""JSBSim's nonlinear flight dynamics as a second world: aircraft files built from a JSBSim model
(``margins aircraft from-jsbsim``) and campaigns flown by it with the aircraft file's digital pitch law
(``margins simulate --engine jsbsim``).  Needs the ``jsbsim`` package; only the command line reaches
this package (through :mod:`.cli`), nothing else in the pipeline imports it.

* :mod:`.grid` -- the default Mach x altitude grids of ``from-jsbsim`` (no imports: the CLI's help prints them).
* :mod:`.model` -- a JSBSim aircraft as an airframe: a working copy, its pitch law bypassed; trim, linearisation.
* :mod:`.fit` -- the paper's seven short-period parameters fitted to a linearised JSBSim airframe, with the residual.
* :mod:`.aircraft_toml` -- ``margins aircraft from-jsbsim``: an aircraft file from a JSBSim model over the grid.
* :mod:`.fly` -- ``margins simulate --engine jsbsim``: flights flown by JSBSim with the file's digital pitch law.
* :mod:`.cli` -- the command line of the JSBSim world (its parsers and commands).
"""
