"""Microbenchmark (issue 23 lead): the bare cost of a PPO update of the size train uses
(128x128 actor and critic, 10 epochs over 6400 samples, Adam), on one torch thread, without
rsl-rl. Run: ~/.cache/slung/venv/bin/python experiments/scripts/ppo_update_bench.py"""
import time, torch
torch.set_num_threads(1)
def mlp(i,o): return torch.nn.Sequential(torch.nn.Linear(i,128),torch.nn.ELU(),torch.nn.Linear(128,128),torch.nn.ELU(),torch.nn.Linear(128,o))
a=mlp(48,12); c=mlp(48,1); opt=torch.optim.Adam(list(a.parameters())+list(c.parameters()),lr=1e-3)
x=torch.randn(6400,48); 
for mb in [4, 1]:
    n=6400//mb
    t=time.time()
    for ep in range(10):
        for k in range(mb):
            xb=x[k*n:(k+1)*n]
            loss=a(xb).pow(2).mean()+c(xb).pow(2).mean()
            opt.zero_grad(); loss.backward(); opt.step()
    print(f"mini-batches {mb}: 10 epochs on 6400 samples, 128x128 actor+critic: {time.time()-t:.3f} s")
