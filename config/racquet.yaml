# A racquet-like rigid body (or a phone) tossed about its middle axis: the Euler top
# with principal moments 1 : 9 : 10 [kg m^2], in the principal frame.  A roughly known
# inertia is enough to start: `eps-ros fit` identifies it from a recording.
/**:
  ros__parameters:
    system: euler_top
    euler_top:
      inertia: [1.0e-3, 0.0, 0.0, 0.0, 9.0e-3, 0.0, 0.0, 0.0, 1.0e-2]
    # the rotation from the sensor's frame to the body frame (x, y, z, w)
    sensor:
      rotation: [0.0, 0.0, 0.0, 1.0]
