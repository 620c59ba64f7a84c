_target_: lightsq.stages.evaluate.Evaluate
seed: ${seed}
