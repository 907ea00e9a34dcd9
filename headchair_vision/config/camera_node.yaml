# camera_node parameters (read-only: set at start).
/**/camera_node:
  ros__parameters:
    source: /dev/video0          # 'render', /dev/videoN, an image folder or a video file
    sequence: driving            # rendered sequence when source=render
    width: 640                   # requested webcam width (px)
    height: 480                  # requested webcam height (px)
    fps: 0.0                     # Hz; 0: the source's own (a video's container rate; 30 for a
                                 # render, a folder, a webcam request)
    render_noise: 2.0            # grey levels: sensor noise of the render / pose-file sources
                                 # (bit-identical frames read as a frozen source); 0: none
    loop: false                  # restart a file/folder/render at its end
    exit_at_end: false           # exit with code 0 when a non-looping input ends
    camera_info_url: ''          # ROS camera_info YAML; empty: use focal_px
    focal_px: 0.0                # px; 0: 0.9375 * image width
    frame_id: camera_optical_frame
    stall_timeout: 1.0           # s without a frame from a live source: ERROR on /diagnostics
    wait_for_subscribers: 0      # first frame only once this many image subscribers are matched
    jpeg_quality: 0              # also publish camera/image_raw/compressed at this JPEG quality; 0: off
