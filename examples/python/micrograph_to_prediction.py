"""Micrograph -> height field -> 3D visibility network -> features -> carbide-content prediction,
with semvis from Python (NumPy arrays in, pandas DataFrames out).

    python examples/python/micrograph_to_prediction.py [--model DIR] [--out DIR]

Without --model it trains the models once with the command line (`semvis train`, which has
libtorch; the Python package predicts without it). Writes OUT/predictions.csv and, when
matplotlib is installed, OUT/network.png.
"""

import argparse
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd

import semvis

ROOT = Path(__file__).resolve().parents[2]
MICROGRAPHS = ROOT / "data" / "micrographs"
TABLE3 = ROOT / "data" / "table3.csv"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, help="folder of `semvis train --out` (default: train one)")
    ap.add_argument("--out", type=Path, default=Path("semvis-example"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. A micrograph as a calibrated height field (the databar cropped by its metadata).
    m = semvis.read_micrograph(MICROGRAPHS / "fbm_h070_256x192_16bit_feibar.tif")
    print(f"micrograph: {m.heights.shape} float32, pixel {m.pixel_size_m} m, crop {m.crop['method']}")

    # 2. Its exact 3D visibility network over 500 random grid points of a 128-pixel copy.
    net = semvis.network(m, nodes="random:500", resample=128, seed=1)
    census = net.triad_census()
    print(f"network: {net.n} nodes, {len(net.edges)} edges, density {net.density:.4f}, "
          f"triangles (type 300) {census['300']}")

    # 3. The article's features of every shipped micrograph (x3, x4, x5 by the article preset).
    features = semvis.analyze(MICROGRAPHS, preset="article")
    print(features[["file", "x3_complexity_2d", "x4_complexity_3d", "x5_density_3d_vn"]].to_string())

    # 4. Two specimens of Table 3 with x3..x5 measured from two of the micrographs.
    specimens = pd.read_csv(TABLE3).head(2).copy()
    for i, name in enumerate(["fbm_h030_256x192_8bit_zeissbar.tif", "fbm_h070_256x192_16bit_feibar.tif"]):
        row = features[features["file"] == name].iloc[0]
        for col in ["x3_complexity_2d", "x4_complexity_3d", "x5_density_3d_vn"]:
            specimens.loc[specimens.index[i], col] = row[col]

    model = args.model
    if model is None:
        model = args.out / "model"
        subprocess.run(
            [str(ROOT / "target" / "release" / "semvis"), "train", "--csv", str(TABLE3),
             "--target", "y_carbide_content", "--features",
             "x1_temperature_c,x2_speed_mm_s,x3_complexity_2d,x4_complexity_3d,"
             "x5_density_3d_vn,x6_carbides", "--out", str(model)],
            check=True, capture_output=True,
        )
    predictions = semvis.predict(model, specimens)
    predictions.to_csv(args.out / "predictions.csv", index=False)
    print(predictions[["specimen", "prediction", "lower", "upper", "in_domain", "outside"]].to_string())

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return
    small = semvis.read_micrograph(MICROGRAPHS / "fbm_h070_256x192_16bit_feibar.tif", resample=128)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.imshow(small.heights, cmap="gray")
    pos = net.node_positions
    for u, v in net.edges[:: max(1, len(net.edges) // 3000)]:
        ax.plot([pos[u, 1], pos[v, 1]], [pos[u, 0], pos[v, 0]], lw=0.2, color="tab:orange", alpha=0.5)
    ax.scatter(pos[:, 1], pos[:, 0], s=2, color="tab:blue")
    ax.set_title(f"3D visibility network: {net.n} nodes, density {net.density:.3f}")
    fig.savefig(args.out / "network.png", dpi=120)
    print(f"figure: {args.out / 'network.png'}")


if __name__ == "__main__":
    main()
