# link_node: one end of the authenticated link between the camera and the chair computer.
# graph.sh --part sets role, split and link_domain (and key_file, link_peers when given).
/**/link_node:
  ros__parameters:
    role: chair                  # vision (sends what the split carries) or chair (receives it)
    split: angles                # angles (vision with the camera) or images (JPEG frames cross)
    link_domain: 100             # ROS_DOMAIN_ID of the link, never the graph's own
    key_file: ~/.config/headchair/link.key   # pairing key (headchair_pair), mode 600
    stamp_window: 0.5            # s, largest |our clock - sender stamp| of an accepted frame
    heartbeat_rate: 20.0         # Hz, heartbeat frames each way
    link_timeout: 0.5            # s without an authenticated frame: link lost (chair end disables)
    disable_on_loss: true        # chair end: headchair/enable false on link loss
    link_discovery: subnet       # subnet (multicast) or static (link_peers only)
    link_peers: ''               # static: ';'-separated addresses of the other computer
