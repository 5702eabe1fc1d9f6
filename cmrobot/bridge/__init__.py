"""The bridge from the rigid model to the beam FEM: the beam frame of a robot at a pose."""

from cmrobot.bridge.beam_model import BeamModel, build_beam_model

__all__ = ["BeamModel", "build_beam_model"]
