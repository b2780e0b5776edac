#!/usr/bin/env python3
"""How well can a gain-free fit order subjects by their brightness at 650 nm?

A fit with a free gain per spectrum (docs/science.md §1.3, `perfuse skin fit`) sees only each spectrum's *shape*:
scaling a spectrum leaves its fitted melanin unchanged. So its melanin can follow the brightness at 650 nm
no better than the shape itself predicts that brightness. This script measures that bound on a spectra
file (`wavelength_nm` then one column per spectrum, `#` comments): each spectrum over 450-680 nm is
scaled to unit length, and the brightness R(650) is predicted from the first K principal components of
those unit spectra by least squares, leaving each subject out of its own fit. It prints the Spearman
rank correlation of the prediction with R(650) for K = 1..6, and of the simple ratios R650/R450 and
R650/R550. Debian's python3 (numpy, scipy):

    /usr/bin/python3 scripts/skin_shape_vs_brightness.py ../shared/data/skin/real_skin_reflectance_nist_odd_subjects_380-800nm.csv
"""
import argparse
import sys

import numpy as np
from scipy.stats import spearmanr


def read_spectra(path):
    rows = [line for line in open(path, encoding="utf-8") if line.strip() and not line.startswith("#")]
    header = rows[0].strip().split(",")
    if header[0] != "wavelength_nm":
        sys.exit(f"{path}: the first column must be wavelength_nm, got {header[0]!r}")
    data = np.array([[float(x) for x in line.strip().split(",")] for line in rows[1:]])
    return data[:, 0], data[:, 1:]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("spectra")
    args = parser.parse_args()
    wavelengths, spectra = read_spectra(args.spectra)
    at = lambda nm: np.array([np.interp(nm, wavelengths, spectra[:, i]) for i in range(spectra.shape[1])])
    r650 = at(650)
    band = (wavelengths >= 450) & (wavelengths <= 680)
    unit = spectra[band, :].T
    unit = unit / np.linalg.norm(unit, axis=1, keepdims=True)
    centred = unit - unit.mean(axis=0)
    _, _, components = np.linalg.svd(centred, full_matrices=False)
    n = len(r650)
    print(f"{n} spectra; Spearman rank correlation with R(650) of a gain-free quantity:")
    print(f"  R650/R450 {spearmanr(r650 / at(450), r650).correlation:+.3f}")
    print(f"  R650/R550 {spearmanr(r650 / at(550), r650).correlation:+.3f}")
    for k in range(1, 7):
        scores = centred @ components[:k].T
        predicted = []
        for i in range(n):
            keep = np.arange(n) != i
            design = np.c_[scores[keep], np.ones(keep.sum())]
            coefficients, *_ = np.linalg.lstsq(design, r650[keep], rcond=None)
            predicted.append(np.r_[scores[i], 1.0] @ coefficients)
        print(f"  R(650) predicted from {k} shape component(s), leave-one-out: "
              f"{spearmanr(predicted, r650).correlation:+.3f}")


if __name__ == "__main__":
    main()
