#pragma once
// The flat state z = (m, upper triangle of P), with P stored row by row:
// (P_00, P_01, ..., P_0n, P_11, ..., P_nn) — the order of trajectory.csv.
namespace statlin {

constexpr int packed_size(int n) {
  return n * (n + 1) / 2;
}

// Index of P_ij (i <= j) within the packed triangle.
constexpr int packed_index(int i, int j, int n) {
  return i * n - i * (i - 1) / 2 + (j - i);
}

// Full row-major n x n matrix from the packed triangle.
template <class T>
void unpack_symmetric(const T* packed, int n, T* full) {
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) full[i * n + j] = full[j * n + i] = packed[packed_index(i, j, n)];
}

template <class T>
void pack_upper(const T* full, int n, T* packed) {
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) packed[packed_index(i, j, n)] = full[i * n + j];
}

}  // namespace statlin
