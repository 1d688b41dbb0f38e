# %% [markdown]
# # beamsense from Python
#
# Simulate in-process, compare strategies in pandas, plot, and (with a server) run the same
# through the REST API. A script with notebook cells (`# %%`): run it as
# `python docs/examples/notebook.py --out out/`, or open it in Jupyter (jupytext) or VS Code.
# CI runs it (tests/app/test_client.py).

# %%
import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after choosing the file backend)

import beamsense  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("--out", type=Path, default=Path("out"))
parser.add_argument("--server", help="a beamsense server's URL, to run through the API too")
args, _ = parser.parse_known_args()  # known only: Jupyter passes its own arguments
args.out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# Push the beams over, or roll through the gap: which costs less depends on their stiffness.
# Force feedback senses them, estimates k and chooses. Nested changes need no dotted strings.

# %%
base = beamsense.RunConfig(beams=beamsense.BeamsConfig(k1=0.02, k2=0.02))
configs = {
    "push": base.replace(strategy="push"),
    "avoid": base.replace(strategy="avoid"),
    "force feedback": base.replace(strategy="force_feedback", control={"tracker": "eq7"}),
}
results = {name: beamsense.simulate(config) for name, config in configs.items()}
for name, r in results.items():
    print(f"{name:15s} {r.outcome:10s} {r.energy.total_mj:7.1f} mJ  mode {r.mode}")

# %%
frames = {name: r.to_dataframe() for name, r in results.items()}
frames["force feedback"][["t_s", "x_m", "pitch_rad", "roll_rad", "energy_mj"]].describe()

# %%
fig, (ax_e, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for name, df in frames.items():
    (line,) = ax_e.plot(df["t_s"], df["energy_mj"], label=name)
    ax_a.plot(df["t_s"], df["pitch_rad"], color=line.get_color(), label=f"{name} pitch")
    ax_a.plot(df["t_s"], df["roll_rad"], "--", color=line.get_color(), label=f"{name} roll")
ax_e.set_ylabel("energy (mJ)")
ax_a.set_ylabel("angle (rad)")
ax_a.set_xlabel("time (s)")
ax_e.legend()
ax_a.legend(fontsize=7, ncol=2)
fig.tight_layout()
plot = args.out / "energy.png"
fig.savefig(plot, dpi=100)
print(f"wrote {plot}")

# %% [markdown]
# A result file round-trips: write it, load it back (also a file downloaded from the API).

# %%
path = args.out / "force_feedback.json"
path.write_text(json.dumps(results["force feedback"].to_json()))
again = beamsense.load_result(path)
assert again.energy.total_mj == results["force feedback"].energy.total_mj
(args.out / "force_feedback.csv").write_text(beamsense.series_csv(again))

# %% [markdown]
# Through the service: the same run, submitted, waited for and exported.

# %%
if args.server:
    with beamsense.Client(args.server) as client:
        served = client.run(configs["push"], timeout_s=300)
        print(
            f"served push: {served.outcome}, {served.energy.total_mj:.1f} mJ (run {served.run_id})"
        )
        client.export(served.run_id, args.out / "served.npz", format="npz")
        client.export(served.run_id, args.out / "served-mjcf.zip", format="mjcf")
