# official-style keys the official code never reads
alpha: 0.2
start_steps: 25000
robot: hopper
shift: morph
algo: iql-star
reg_weight: ~
weight: no
seed: 18446744073709551615
