"""The steady-state rule: when a run's Cd(t) has settled (a plateau, or whole lift periods with the same
mean Cd), its mean, uncertainty, Strouhal number and lift amplitude; and the lift-growth guard that
keeps a wake on its way to shedding from being called steady."""
from __future__ import annotations

import numpy as np


def running_mean(t, y, width: float):
    """Centred running mean of y(t) over ``width`` (uniform sampling assumed); the ends use what exists."""
    if width <= 0 or len(t) < 3:
        return y
    dt = (t[-1] - t[0]) / (len(t) - 1)
    k = max(int(round(width / dt)), 1)
    if k <= 1:
        return y
    csum = np.concatenate([[0.0], np.cumsum(y)])
    idx = np.arange(len(y))
    lo = np.clip(idx - k // 2, 0, len(y))
    hi = np.clip(idx + k - k // 2, 0, len(y))
    return (csum[hi] - csum[lo]) / (hi - lo)


def upward_crossings(y, hysteresis: float):
    """Indices i where y crosses zero upwards between i and i + 1, counting a crossing only after y
    has been below -hysteresis since the last one (so noise near zero does not count)."""
    out = []
    armed = False
    for i in range(len(y) - 1):
        if y[i] < -hysteresis:
            armed = True
        if armed and y[i] < 0 <= y[i + 1]:
            out.append(i)
            armed = False
    return np.asarray(out, dtype=np.int64)


def steady_state(t, cd, cl, rule: dict, dp=None) -> dict | None:
    """Decide whether Cd(t) is steady and return its mean and uncertainty, else None.

    Non-shedding wake: the means of Cd over the last three windows of ``window`` t* lie within
    ``tol`` (relative) of each other (two windows alone were fooled by a transient overshoot).
    Shedding wake (Cl amplitude above
    ``cl_threshold``): Cd averaged over the last ``periods`` whole lift periods differs from the
    average over the ``periods`` before by less than ``tol``; the Strouhal number comes from the
    mean lift period.  Where the lift exceeds the threshold but is not (yet) periodic (irregular
    crossings, or fewer than 2 ``periods`` + 1 of them: at St ~ 0.14 that is ~60 t*), the mean rule
    decides, and the rule text says the lift was irregular; so it does for a regular lift faster than
    ``st_max``, which is not the wake's.  Without this fallback the paper's base
    case (D/dx 30, lift 0.1-0.19 with no regular period) never stopped although its Cd sat on a
    plateau from t* 14 to 30.  The uncertainty is the spread of the averages compared.

    ``dp``: the probes' pressure difference (in rho0 U^2), when the rule's ``dp_probes`` is on; the mean rule then
    also waits until its means over the same three windows lie within ``tol`` of each other, relative to
    max(|dp|, 1): where the answer includes dp, as in the channel's steady benchmark, a Cd that has settled
    is not enough (at D/dx 15 the channel's Cd held to 0.3 % over t* 10-22 while dp fell by 5 %).
    """
    t = np.asarray(t)
    if len(t) < 8 or t[-1] < rule["t_min"]:
        return None
    cd = np.asarray(cd)
    # particle noise puts Cl oscillations of a few hundredths at t* periods << 1 (measured St ~ 4 at
    # D/dx 12); a running mean over ``smooth`` t* removes them and keeps shedding (St ~ 0.1-0.3)
    cl_raw = np.asarray(cl)
    cl = running_mean(t, cl_raw, rule.get("smooth", 1.0))
    recent = t >= t[-1] - 2 * rule["window"]
    cl_rec = cl[recent]
    amp = 0.5 * (cl_rec.max() - cl_rec.min()) if cl_rec.size else 0.0
    if lift_growing(t, cl, rule):
        return None
    lift_note = ""
    if amp > rule["cl_threshold"]:
        periodic = _periodic_steady(t, cd, cl, cl_raw, cl_rec, amp, rule)
        if periodic == "unsteady":
            return None
        if periodic is not None:
            return periodic
        lift_note = " (lift above threshold but not periodic)"
    w = rule["window"]
    # the three windows must all lie after t_min: the start-up transient is not part of the answer
    # (with t_min alone, the Takeda base case stopped at t* 13.3 on windows reaching back to t* 1.3)
    if t[-1] - max(t[0], rule["t_min"]) < 3 * w:
        return None
    means = _last_window_means(t, cd, w)
    last = means[0]
    spread = max(means) - min(means)
    if spread > rule["tol"] * abs(last):
        return None
    dp_note = ""
    if dp is not None and rule.get("dp_probes", False):
        dp_means = _last_window_means(t, np.asarray(dp), w)
        if max(dp_means) - min(dp_means) > rule["tol"] * max(abs(dp_means[0]), 1.0):
            return None
        dp_note = ", and so did the probes' pressure difference"
    return {"rule": f"mean: running mean of Cd over {w:g} t* changed < {rule['tol']:g} across 3 windows{lift_note}"
                    f"{dp_note}",
            "cd": float(last), "cd_uncertainty": float(spread), "strouhal": float("nan"),
            "cl_amplitude": float(amp), "window": (float(t[-1] - w), float(t[-1]))}


def _last_window_means(t, y, w: float) -> list[float]:
    """The means of y over the last three windows of w t*, the latest first."""
    return [float(y[(t > t[-1] - (k + 1) * w) & (t <= t[-1] - k * w)].mean()) for k in range(3)]


def lift_growing(t, cl, rule: dict) -> bool:
    """Whether the amplitude (half range) of the smoothed lift over the last 2 ``window`` t* exceeds
    ``lift_growth`` times that of the 2 ``window`` before, above a floor of a tenth of ``cl_threshold``: a
    wake on its way to shedding has a Cd that barely moves while its lift grows, and is not steady yet."""
    growth = rule.get("lift_growth")
    # two steady windows each, so that each spans a whole shedding period (St 0.14 is 7 t*): over a shorter
    # window the half range of a steady sine depends on its phase
    w = 2 * rule["window"]
    if growth is None or t[-1] - t[0] < 2 * w:
        return False
    last = cl[t > t[-1] - w]
    before = cl[(t > t[-1] - 2 * w) & (t <= t[-1] - w)]
    if not last.size or not before.size:
        return False
    amp_last = 0.5 * (last.max() - last.min())
    amp_before = 0.5 * (before.max() - before.min())
    return amp_last > 0.1 * rule["cl_threshold"] and amp_last > growth * amp_before


def _periodic_steady(t, cd, cl, cl_raw, cl_rec, amp, rule):
    """The whole-period rule of ``steady_state``: its answer, "unsteady" when the lift is periodic
    but Cd still changes, or None when the lift has no regular period to average over."""
    centred = cl - np.mean(cl_rec)
    up = upward_crossings(centred, 0.5 * amp)
    k = int(rule["periods"])
    if len(up) < 2 * k + 1:
        return None
    # linear interpolation of the upward zero crossings
    tc = t[up] - centred[up] * (t[up + 1] - t[up]) / (centred[up + 1] - centred[up])
    periods = np.diff(tc[-2 * k - 1:])
    if np.std(periods) > 0.25 * np.mean(periods):
        return None  # irregular lift (noise, or shedding still settling)
    if 1.0 / np.mean(periods) > rule.get("st_max", np.inf):
        return None  # too fast for the wake: an acoustic mode of the box, not shedding
    a, m, b = tc[-2 * k - 1], tc[-k - 1], tc[-1]
    first = cd[(t >= a) & (t < m)].mean()
    last = cd[(t >= m) & (t < b)].mean()
    if abs(last - first) > rule["tol"] * abs(last):
        return "unsteady"
    period = (b - m) / k
    sel = (t >= m) & (t < b)
    return {"rule": f"periodic: Cd over {k} whole lift periods changed < {rule['tol']:g}",
            "cd": float(last), "cd_uncertainty": float(abs(last - first)), "strouhal": float(1.0 / period),
            # RMS-based amplitude of the raw lift over whole periods: unbiased by the smoothing
            "cl_amplitude": float(np.sqrt(2.0) * np.std(cl_raw[sel])), "window": (float(m), float(b))}


def lift_spectrum_peak(t, cl, t_from: float, st_max: float = 1.0) -> dict:
    """The Strouhal number of the largest peak of the lift's power spectrum, for a wake whose lift is not
    regular enough for the whole-period rule: St = f D / U of the largest periodogram value (Hann window,
    zero-padded 8 times) with 2 / T < f <= ``st_max`` over t* >= ``t_from`` (the record after the start-up).

    ``share``: the fraction of the power below ``st_max`` within one frequency bin 1 / T of the peak.
    ``p_noise``: Fisher's (1929) g test on the plain periodogram at the record's own frequencies k / T in the
    same band, the chance that broad-band noise puts so large a part of the power into one ordinate,
    N (1 - g)^(N - 1) for N ordinates and g the largest one's share; it accounts for the record's length,
    which ``share`` alone does not (noise reaches a share of 0.7 over 11 t*, 0.3 over 40 t*).
    ``resolution``: 1 / T, the spacing of independent frequencies; the peak is known to about half of it.
    NaN where fewer than 32 samples or 4 t* remain."""
    nan = {"strouhal": float("nan"), "share": float("nan"), "p_noise": float("nan"), "resolution": float("nan")}
    t = np.asarray(t, dtype=float)
    sel = t >= t_from
    if sel.sum() < 32:
        return nan
    ts, y = t[sel], np.asarray(cl, dtype=float)[sel]
    span = ts[-1] - ts[0]
    if span < 4.0 or not np.all(np.isfinite(y)):
        return nan
    dt = span / (len(ts) - 1)
    y = y - y.mean()
    power = np.abs(np.fft.rfft(y * np.hanning(len(y)), n=8 * len(y))) ** 2
    freq = np.fft.rfftfreq(8 * len(y), dt)
    band = (freq > 2.0 / span) & (freq <= st_max)
    plain = np.abs(np.fft.rfft(y)) ** 2
    plain_freq = np.fft.rfftfreq(len(y), dt)
    ordinates = plain[(plain_freq > 2.0 / span) & (plain_freq <= st_max)]
    if not band.any() or power[band].sum() == 0.0 or ordinates.size < 2:
        return nan
    peak = freq[band][np.argmax(power[band])]
    near = band & (np.abs(freq - peak) <= 1.0 / span)
    g = ordinates.max() / ordinates.sum()
    count = ordinates.size
    return {"strouhal": float(peak), "share": float(power[near].sum() / power[band].sum()),
            "p_noise": float(min(1.0, count * (1.0 - g) ** (count - 1))), "resolution": float(1.0 / span)}


#: a spectral peak counts as shedding where noise would make it less often than this (Fisher's g test) and
#: where the record spans this many of its periods (a slow wander of two periods also stands out)
SPECTRUM_P_NOISE_MAX = 0.01
SPECTRUM_PERIODS_MIN = 4.0


def spectral_shedding(found: dict) -> bool:
    """Whether a ``lift_spectrum_peak`` answer is a shedding frequency rather than noise or a slow wander."""
    st, p_noise, res = (found.get(k, np.nan) for k in ("strouhal", "p_noise", "resolution"))
    return bool(np.isfinite(st) and p_noise <= SPECTRUM_P_NOISE_MAX and st >= SPECTRUM_PERIODS_MIN * res)
