"""The paper's experiments (Sec. IV): Figures 3 to 8 and Table I, on the hex grid and on the robots.

``*.toml`` here are the experiments' configs (:mod:`~scenarios.paper.experiments` reads
them); :mod:`~scenarios.paper.analyses` turns stored runs into figures, tidy CSVs and
verdicts; :mod:`~scenarios.paper.mechanism` measures what the arbitrator saw;
:mod:`~scenarios.paper.reproduce` is ``robotsim paper``; :mod:`~scenarios.paper.readings`
reruns the claims under each reading of the paper; :mod:`~scenarios.paper.physics` runs
them on the pymunk robots.
"""
