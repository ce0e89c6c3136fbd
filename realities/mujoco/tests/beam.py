"""The Euler-Bernoulli cantilever with a tip body, in closed form (independent of the MuJoCo
model): a uniform beam of bending rigidity EI, mass per length mu and length L, clamped at
x = 0, carrying at x = L a rigid body of mass M and moment of inertia J about the tip.

With W(x) = A (cosh bx - cos bx) + B (sinh bx - sin bx) (the clamped end's conditions) and the
tip's conditions EI W''(L) = J w^2 W'(L) (moment) and EI W'''(L) = -M w^2 W(L) (shear),
b^4 = mu w^2 / EI, the frequencies are the roots lambda = bL of

    det [[ch + c - j l^3 (sh + s),   sh + s - j l^3 (ch - c)],
         [sh - s + r l (ch - c),     ch + c + r l (sh - s)]] = 0,

c = cos l, s = sin l, ch = cosh l, sh = sinh l, r = M/(mu L), j = J/(mu L^3). With j = 0 it is
1 + cos l cosh l + r l (cos l sinh l - sin l cosh l) = 0 (the reference notes' form), with
r = j = 0 the bare cantilever's 1 + cos l cosh l = 0. Roots by bisection on a sign change.
"""

import math


def determinant(lam, r, j):
    c, s = math.cos(lam), math.sin(lam)
    ch, sh = math.cosh(lam), math.sinh(lam)
    a11 = ch + c - j * lam**3 * (sh + s)
    a12 = sh + s - j * lam**3 * (ch - c)
    a21 = sh - s + r * lam * (ch - c)
    a22 = ch + c + r * lam * (sh - s)
    # Scaled by 1/cosh^2 so large roots stay well conditioned.
    return (a11 * a22 - a12 * a21) / (ch * ch)


def roots(r, j, count=3, step=1e-3):
    """The first `count` roots lambda_n = b_n L."""
    out = []
    lam = step
    f = determinant(lam, r, j)
    while len(out) < count:
        nxt = lam + step
        g = determinant(nxt, r, j)
        if f == 0.0:
            out.append(lam)
        elif f * g < 0.0:
            lo, hi, flo = lam, nxt, f
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                fm = determinant(mid, r, j)
                if fm == 0.0 or hi - lo < 1e-15:
                    break
                if flo * fm < 0.0:
                    hi = mid
                else:
                    lo, flo = mid, fm
            out.append(0.5 * (lo + hi))
        lam, f = nxt, g
    return out


def frequencies(ei, mu, length, tip_mass=0.0, tip_inertia=0.0, count=3):
    """Angular frequencies (rad/s) of the cantilever with the tip body."""
    r = tip_mass / (mu * length)
    j = tip_inertia / (mu * length**3)
    scale = math.sqrt(ei / (mu * length**4))
    return [lam * lam * scale for lam in roots(r, j, count)]
