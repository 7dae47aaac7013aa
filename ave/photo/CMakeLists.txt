# ave_photo: photo metadata (Exiv2) and camera intrinsics
