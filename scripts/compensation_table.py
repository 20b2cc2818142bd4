"""The hold / interval / continuous-time table of docs/results.md from the eps_sweep of four
`geso simulate` runs (scripts/regenerate-figures.sh writes them). Prints markdown."""
import json

runs = {
    "hold": "docs/figures/hold/summary.json",
    "interval": "docs/figures/summary.json",
    "continuous": "docs/figures/continuous/summary.json",
    "paper": "docs/figures/paper-setup/summary.json",
}
data = {k: json.load(open(v))["eps_sweep"] for k, v in runs.items()}


def cell(e):
    status = "" if e["status"] == "ok" else f" ({e['status']})"
    return f"{e['rms_error']:.3e} m{status}"


print("| eps | RMS e_y, hold | RMS e_y, interval (default) | hold / interval "
      "| RMS e_y, continuous-time loop | RMS e_y, `--setup paper` |")
print("|---|---|---|---|---|---|")
for h, i, c, p in zip(data["hold"], data["interval"], data["continuous"], data["paper"]):
    eps = f"{h['eps']:g}" + (" (nominal)" if h["eps"] == 1 else "")
    print(f"| {eps} | {cell(h)} | {cell(i)} | {h['rms_error'] / i['rms_error']:.1f}x "
          f"| {cell(c)} | {cell(p)} |")
