"""coach-study: run user studies of interactive machine learning reproducibly.

Notation, as in the thesis: s the state (observation), a = P(s) the policy's action, h in
{-1, 0, +1} a participant's correction per action dimension, e the error magnitude, β the
human model's learning rate, H(s) the model of the human feedback, α(s) = |H(s)| + bias the
adaptive learning rate, c_k the credit of the step k control periods back. Arrays carry a leading
run axis B: N simulated participants are one batch.

Modules: :mod:`study.protocol` (files and schema), :mod:`study.plan` (runs and seeds),
:mod:`study.features`, :mod:`study.credit`, :mod:`study.coach` (learner), :mod:`study.teacher`
(simulated participants), :mod:`study.runner`, :mod:`study.store`, :mod:`study.cli`.
"""

from study.coach import Coach, CoachParams
from study.features import RBFGrid
from study.protocol import Protocol, ProtocolError, load
from study.teacher import CorrectiveTeacher, TeacherModel

__all__ = ["Coach", "CoachParams", "CorrectiveTeacher", "Protocol", "ProtocolError", "RBFGrid", "TeacherModel", "load"]
