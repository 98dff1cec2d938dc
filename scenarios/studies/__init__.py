"""Studies beyond the paper: robustness studies as data, sweeps, agreement and transfer.

A study is a TOML file (``*.toml`` here; :mod:`~scenarios.studies.config` reads it),
planned into runs (:mod:`~scenarios.studies.plan`), run (:mod:`~scenarios.studies.run`)
and analysed (:mod:`~scenarios.studies.analyse`). :mod:`~scenarios.studies.transfer`
evolves Pavlovian nets in both worlds, :mod:`~scenarios.studies.sweep` sweeps brain
parameters, :mod:`~scenarios.studies.agreement` measures how the two worlds agree and
:mod:`~scenarios.studies.pavlovian` assesses the evolved net.
"""
