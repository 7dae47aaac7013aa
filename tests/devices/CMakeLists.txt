ave_add_optional_modules(framing hid aoa rig)
