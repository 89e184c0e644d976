"""ArUco block localisation and ZED skeleton to arm obstacles."""
