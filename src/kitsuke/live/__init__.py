"""Live try-on: camera or video in, pose and cloth on two pipelined threads, display out."""
