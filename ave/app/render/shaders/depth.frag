in float v_z;
layout(location = 0) out float o_depth;
void main() { o_depth = v_z; }
