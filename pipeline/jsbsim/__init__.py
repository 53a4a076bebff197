"""JSBSim's nonlinear flight dynamics as a second world: aircraft files built from a JSBSim model
(:mod:`.aircraft_toml`, ``margins aircraft from-jsbsim``) and campaigns flown by it with the aircraft
file's digital pitch law (:mod:`.fly`, ``margins simulate --engine jsbsim``).  Needs the ``jsbsim``
package; nothing else in the pipeline imports this package."""
