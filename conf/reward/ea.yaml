# R-EA: the reward of Pagliuca, Milano & Nolfi (2020), used by the paper for evolution
name: ea
alive: null   # alive bonus per step; null: the robot's own (Ant 0.01, Humanoid 0.75; the others have none)
stall: null   # weight of the stall cost mean(a^2); null: the robot's own (Ant, Humanoid 0.01; the others have none)
