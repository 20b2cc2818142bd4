"""The design-choice table of docs/guide/bandwidth.md: `geso analyze` (sampled loop, the stage's y axis with
its 50 us current lag, interval compensation, 1 nm white sensor noise) over the observer
order m at w_o = 300 rad/s and over w_o at m = 5. Needs the release build
(`cargo build --release -p apps`). Prints markdown."""
import json
import subprocess

GESO = "./target/release/geso"


def row(label, args):
    out = subprocess.run([GESO, "analyze", "-f", "json", "--noise", "1e-9", *args],
                         check=True, capture_output=True, text=True).stdout
    s = json.loads(out)["sampled"]
    m = s["margins"]
    r = s["eps_range"]
    lo, hi = r["low"], r["high"]
    pm = m["phase_deg"]
    n = s["noise"]
    print(f"| {label} | ({lo:.3f}, {hi:.3f}) | {m['gain_db']['value']:.1f} / "
          f"{m['gain_low_db']['value']:.1f} dB | {pm['value']:.1f} deg at {pm['omega']:.0f} rad/s "
          f"| {m['delay_s']['value'] * 1e3:.3f} ms | {m['modulus']['value']:.3f} "
          f"| {n['position']:.3g} m | {n['force']:.3g} N |")


print("| design | stable eps | gain margins | phase margin | delay margin "
      "| modulus margin | RMS position from 1 nm noise | RMS force from it |")
print("|---|---|---|---|---|---|---|---|")
for m in [1, 2, 3, 5, 7]:
    row(f"m = {m}, w_o = 300", ["-m", str(m)])
for w in [100, 200, 500, 1000]:
    row(f"m = 5, w_o = {w}", ["-w", str(w)])
