// The translation unit that precompiles the headers every module reuses (orthocal_pch in
// CMakeLists.txt); it has no code of its own.
