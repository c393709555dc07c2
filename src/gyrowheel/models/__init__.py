"""The benchmark models: one package per model (gyrowheel.models.<name>), one registry line each."""
