"""Evaluation: metrics (PSNR, SSIM), real rolling-shutter pairs against their global-shutter truth, the paper's
experiment, and methods evaluated but not used by the commands (homography mixtures)."""
