# humanoid with the paper's population size, hidden units and step budget
name: humanoid
pop_size: 500
hidden: 250
max_steps: 100000000
small_steps: 10000000  # scale=small budget
