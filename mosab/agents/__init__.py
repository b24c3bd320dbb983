"""Agents behind one batched interface (:mod:`mosab.agents.base`, built from
the config by :func:`~mosab.agents.base.make_agent`): the non-learned
baselines (:mod:`~mosab.agents.simple`: oracle, random;
:mod:`~mosab.agents.sgolam`; their path follower :mod:`~mosab.agents.follower`)
and the learned agent (:mod:`~mosab.agents.learned` and its parts)."""
