"""The paper reproduced: :func:`reproduce` computes, :mod:`cmrobot.report.render` writes
``report.md`` and a self-contained ``report.html``."""

from cmrobot.report.reproduction import Reproduction, reproduce

__all__ = ["Reproduction", "reproduce"]
