# R-RL: PyBullet's default locomotion reward
name: rl
