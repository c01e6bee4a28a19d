"""Benchmarks: compensation quality of every controller, and the speed of the model, the simulation
and the envs. Each returns dataclasses or dicts; ``delta_gym.report`` prints and plots them."""
