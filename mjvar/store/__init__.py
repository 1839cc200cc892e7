"""What a run leaves on disk: checkpoints and controller files (`checkpoint`), the run
log (`runlog`: run.json, progress.jsonl) and atomic writes (`fileio`)."""
