#pragma once
// The fixture's one public header: in low/include/low/, in namespace ave::low, as the names rule
// of tools/check_layers.py asks.
namespace ave::low {
int answer();
}
