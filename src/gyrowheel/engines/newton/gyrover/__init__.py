"""The robot (model ``gyrover``) built with Newton's ModelBuilder: build.py, mapping.py, bodies.py, sim.py."""
