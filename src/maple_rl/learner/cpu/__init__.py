"""The CPU machinery of the learner, in one place; `HybridSAC` chooses it once (`sac.kernels`).

- `kernels.CpuKernels`: the update's pieces behind `learner.kernels.PlainKernels`'s methods;
- `stacked`: the stacked MLPs as one autograd node per call, oneDNN matmuls with bias and ReLU fused,
  bf16 row padding; `weight_cache`: their weights cast and cut per member once per weight version;
- `relu`, `policy_objective`: numba passes (the bf16 ReLU backward; the policy objective in fp32);
- `cpuinfo`: the CPU's model, instruction sets and bf16 units;
- `threads`, `allocator`: process-wide settings (torch's thread count, glibc's malloc), which the
  trainer's setup and the benchmarks make, never a learner.

docs/performance.md#learner-the-update explains each piece.
"""
