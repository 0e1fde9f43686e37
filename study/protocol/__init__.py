"""Protocols: the schema, reading files, the plan of runs and seeds, and the study scales.

- :mod:`study.protocol.schema`: the pydantic models of a protocol file;
- :mod:`study.protocol.files`: :func:`~study.protocol.files.load` and
  :func:`~study.protocol.files.parse`, the shipped protocols;
- :mod:`study.protocol.messages`: validation errors as one line per problem;
- :mod:`study.protocol.populations`: the population and profile files a protocol names;
- :mod:`study.protocol.plan`: every run a protocol asks for, each with its own seed;
- :mod:`study.protocol.scale`: the quick scale;
- :mod:`study.protocol.limits`: the largest numbers a protocol may ask for.

The package imports none of them: the schema loads the tasks, learners and participants, and
``study --help`` shows the scales and limits without them.
"""
