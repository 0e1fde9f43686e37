"""Calibration: the simulated teacher model fitted to people's live sessions.

Notation as in the thesis: s the state (observation), a the agent's action, h the correction,
P_T the teacher's policy (the task's oracle); ε the chance of feedback per step, η of a wrong
sign, d the reaction delay and H the anticipation horizon, both in control steps of T seconds.

- :mod:`study.calibration.sessions`: each live corrective run's steps, rebuilt by replay;
- :mod:`study.calibration.estimators`: the estimators (likelihoods and their maxima);
- :mod:`study.calibration.fit`: a participant's fit and its bootstrap intervals;
- :mod:`study.calibration.population`: the spread between participants;
- :mod:`study.calibration.files`: the profile and population files;
- :mod:`study.calibration.calibrate`: a study file in, its fits out (``study calibrate``);
- :mod:`study.calibration.recovery`: parameter recovery, simulated teachers at the keyboard;
- :mod:`study.calibration.sizes`: the least a fit needs, and the bootstrap's replicates.

The package imports none of them: ``study --help`` reads the sizes without the fit's libraries.
"""
