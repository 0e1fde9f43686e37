"""coach-study: run user studies of interactive machine learning reproducibly.

Notation, as in the thesis: s the state (observation), a = P(s) the policy's action, h in
{-1, 0, +1} a participant's correction per action dimension, e the error magnitude, β the
human model's learning rate, H(s) the model of the human feedback, α(s) = |H(s)| + bias the
adaptive learning rate, c_k the credit of the step k control periods back, θ a policy's
parameters and M the roll-outs per update of policy search. Arrays carry a leading run axis B: N
simulated participants are one batch.

The packages, each depending only on those before it:

- :mod:`study.errors`: the base of the errors the ``study`` command reports in one line;
- :mod:`study.interfaces`: the step and roll-out interfaces, and the records of an episode;
- :mod:`study.credit`: delay densities and the credit assigner's buffer;
- :mod:`study.approximators`: RBF grids, Takagi-Sugeno rule bases, boxes;
- :mod:`study.learners`: the catalogue and one module per learner;
- :mod:`study.participants`: simulated teachers, teleoperator and gesture channel;
- :mod:`study.protocol`: the schema, files, the plan of runs and seeds, the scales;
- :mod:`study.store`: the SQLite study file; :mod:`study.roster`, :mod:`study.export`;
- :mod:`study.running`: the step loop, the roll-out loop, simulate and resume;
- :mod:`study.live`: the participant's window and live sessions;
- :mod:`study.cli`: the ``study`` command.
"""
