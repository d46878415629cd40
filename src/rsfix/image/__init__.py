"""Images: luma (the paper's RGB-to-YUV step), the frame types, sampling (remap, warp, mix), files and
outputs, dtypes."""

from .dtype import data_range, to_rgb8
from .io import read_image, write_image
from .luma import BT601, luma_255, luma_u8, to_luma
from .outputs import atomic_path, check_output
from .sampling import mix_images, pixel_grid, remap_image, warp_affine

__all__ = ["data_range", "to_rgb8", "atomic_path", "check_output", "read_image", "write_image", "BT601",
           "luma_255", "luma_u8", "to_luma", "mix_images", "pixel_grid", "remap_image", "warp_affine"]
