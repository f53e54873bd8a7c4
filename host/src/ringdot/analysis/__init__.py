"""Design and error analysis of the codings: RUPSOOK design (§5), UPSOOK outages (§3), UFSOOK BER
(§2)."""
