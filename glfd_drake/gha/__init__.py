"""The epsilon-GHA map (HAP planner): IK candidates, the wavefront planner and the region R*."""
