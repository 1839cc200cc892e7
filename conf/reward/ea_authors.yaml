# R-EA of the Humanoid as the authors' code computes it: alive bonus 1.0 and no stall term,
# where the paper's text (reward=ea) gives 0.75 and -0.01 mean(a^2). With task.hidden=64
# (the authors' code; the paper says 250) these are "the authors' settings" of issue 17:
#   python -m mjvar.train task=humanoid reward=ea_authors task.hidden=64
# Allowed with task=ant too (there it replaces Ant's 0.01 and 0.01); refused on the robots
# whose R-EA has no alive or stall term (Hopper, Walker2d, HalfCheetah). Its name is `ea`
# (the reward set), so run names built from ${reward.name} are those of reward=ea: a sweep
# of reward=ea,ea_authors in one directory needs ${hydra:runtime.choices.reward} in its
# hydra.sweep.subdir (else the second run finds the first's checkpoint and is refused).
name: ea
alive: 1.0
stall: 0.0
