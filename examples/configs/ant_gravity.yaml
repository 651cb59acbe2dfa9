# OTDF on ant with the gravity shift: the values the official code actually runs with
# (config/otdf/ant_gravity.yaml + train_otdf.py argparse defaults + run.sh).
# Use: otdf train --config examples/configs/ant_gravity.yaml --source SRC.hdf5 --target TAR.hdf5 --out RUN
robot: ant
shift: gravity
algo: otdf
backbone: iql
batch_size: 128      # per domain: 128 source + 128 target transitions per step
actor_lr: 3.0e-4
critic_lr: 3.0e-4
gamma: 0.99
tau: 0.005
lam: 0.7             # IQL expectile
temp: 3.0            # IQL advantage inverse temperature
hidden_sizes: 256
steps: 1.0e+6        # gradient steps of the run (official --steps)
max_step: 1.0e+6     # T_max of the cosine actor-LR schedule (official yaml; not the run length)
actor_weighting: batch_mean  # official: mean(exp_adv) x uniform BC (per_sample: the IQL paper's AWR)
eval_freq: 10000
eval_episodes: 10
proportion: 0.8      # the argparse default overrides the yaml's dead 0.25
reg_weight: 0.5       # official run.sh / argparse default
weight: true         # run.sh passes --weight
vae_steps: 10000     # CVAE pre-training on the target data, lr 1e-3
vae_lr: 1.0e-3
