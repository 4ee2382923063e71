"""Work over many runs: executors, sweeps, the paired ablation (compare), the lambda study, the
robustness Monte-Carlo, the frozen-time diagnostic, the erratum's evidence and reproduce."""
