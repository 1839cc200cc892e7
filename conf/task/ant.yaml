# ant with the paper's population size, hidden units and step budget
name: ant
pop_size: 40
hidden: 50
max_steps: 50000000
small_steps: 5000000   # scale=small budget
