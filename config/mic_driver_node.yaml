# Defaults of the microphone driver node (ROS 2 parameter file layout).
# Units: s, Hz, full-scale amplitude (1.0 = the largest sample the format holds).
# The comment after a key is its ROS parameter description; the allowed values are the
# node's table in repatt_ros/ros/node_params.py (ros2 param describe shows both).
# Readings: mic/intensity = gain * RMS per period (linear), mic/intensity_db = 20 log10(RMS) (dBFS),
# mic/repulsion, mic/attraction = gain * band RMS (when both bands are set).
mic_driver_node:
  ros__parameters:
    source: device              # device: capture with sounddevice (PortAudio) | file: replay a WAV file
    file: ""                    # WAV path, for source: file (multichannel is mixed down by the mean)
    loop: false                 # source file: start again at the end; false: stop and exit
    rate: 1.0                   # source file: playback speed, 1.0 real time (node clock, use_sim_time
                                # friendly), 2.0 twice as fast, 0 = as fast as possible
    wait_for_subscribers: 0     # source file: replay starts once mic/intensity has this many subscribers
    device: ""                  # source device: input name (substring) or index; "" = system default
    sample_rate: 48000          # Hz, source device (a file has its own)
    block_size: 0               # frames per audio callback, source device; 0 = PortAudio's choice
    channels: 1                 # captured channels, source device (mixed down by the mean)
    period: 0.0                 # s per reading; 0 = 1 / robot.control_rate of params.yaml (1/40 s)
    gain: 1.0                   # intensity = gain * RMS; calibrate: gain = signal.ambient / room RMS
    silence_threshold: 1.0e-4   # full-scale RMS below which a period is silent (-80 dBFS), warned
    repulsion_hz: 1000.0        # Hz, centre of the repulsion band (FFT bins in [centre -+ width/2]);
                                # both centres 0 = no bands: only mic/intensity(_db) published
    repulsion_width_hz: 400.0   # Hz, full width of the repulsion band
    attraction_hz: 3000.0       # Hz, centre of the attraction band (0 with repulsion_hz 0: no bands)
    attraction_width_hz: 400.0  # Hz, full width of the attraction band
