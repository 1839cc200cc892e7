"""Evaluating controllers: the batched population evaluator over the kernel
(`evaluator`), its backends (threads, processes, Ray: `parallel`) and the one episode
loop of the dm_control environments (`rollout`)."""
