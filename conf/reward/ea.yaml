# R-EA: the reward of Pagliuca, Milano & Nolfi (2020), used by the paper for evolution
name: ea
