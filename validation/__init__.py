"""Cross-validation of zrp against Pinocchio and MuJoCo."""
