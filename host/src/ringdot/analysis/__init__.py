"""Design and error analysis of the codings: SPB math of the RUPSOOK camera slip and its
measurement (``spb``: eq. 5.3, 5.13–5.17, 5.21, 5.23, 5.24, odd/even M), RUPSOOK design for a
program (``rupsook``, §5), UPSOOK outages (``upsook``, §3), UFSOOK BER (``ufsook``, §2)."""
