"""The speed-accuracy constraint (Eq. 3), pI_p (Eqs. 8-9), robot indices (Eqs. 4-5), the fit."""
