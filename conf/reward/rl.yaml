# R-RL: PyBullet's default locomotion reward
name: rl
alive: null   # bonus per step while upright (fallen: -1); null: the robot's own (Humanoid 2.0, the others 1.0)
stall: null   # weight of the stall cost mean(a^2); null: the robot's own (Humanoid 0.425, the others 0.1)
