"""The pre-training stage: a teacher's rollouts (data.py) and the clone a run starts from
(stage.py, ``mosab pretrain``). Below both the trainer and the benchmarks, which read it."""
