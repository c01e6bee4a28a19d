"""Controllers behind one interface (``Controller``): static compensators, the hand-made
feed-forward, the 1 kHz laws (identified dynamics, fitted law, force feedback), trained residual
policies, and the policy file format."""

from delta_gym.control.base import Controller, StaticController
from delta_gym.control.dynamics_ff import FittedLawController, IdentifiedDynamicsController, IdentifiedDynamicsLaw
from delta_gym.control.feedforward import FeedforwardController
from delta_gym.control.force_feedback import ForceFeedbackController
from delta_gym.control.residual import ResidualPolicyController

__all__ = [
    "Controller",
    "FeedforwardController",
    "FittedLawController",
    "ForceFeedbackController",
    "IdentifiedDynamicsController",
    "IdentifiedDynamicsLaw",
    "ResidualPolicyController",
    "StaticController",
]
