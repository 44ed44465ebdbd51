# The server side of the seed's split (its sensor client publishes; this learns and renders):
# frames and poses arrive as ROS 2 topics over Fast DDS (from launch/dds_publish.yaml on the
# sensor machine, or a ROS 2 driver); they are tracked against the mesh, ray-cast, learned from;
# the emitters are fitted; and the AR frames go back out on /relume/ar, where the sensor side,
# rqt or RViz shows them. On two machines, give both the same domain_id (ROS_DOMAIN_ID) on one
# multicast-capable network:
#   sensor:  relume run launch/dds_publish.yaml dataset=../shared/data/room_a
#   server:  relume run launch/dds_server.yaml mesh=../shared/data/room_a/mesh/scene.ply \
#              objects=../shared/data/room_a/virtual/objects.json out=/tmp/server
mode: lockstep
args:
  mesh: {doc: "the room's mesh"}
  objects: {doc: "virtual objects (relume YAML or the datasets' objects.json)"}
  out: {default: out/dds_server}
  frames: {default: 0, doc: "frames to receive; 0 = until the publisher leaves"}
  learn_frames: {default: 30, doc: "frames learned before AR starts"}
  spp: {default: 2}
  shutter_s: {default: 0, doc: "the colour camera's exposure time, s: samples its motion blurs count less (a frame's reported exposure where it has one); 0 = off"}
  calibration: {default: "", doc: "calibration file; empty = from the camera info"}
  domain_id: {default: 0}
  durability: {default: transient_local, doc: "transient_local (frames written before the match too) or volatile (a ROS 2 driver's default)"}
  reliability: {default: reliable}
  tracking: {default: passthrough, doc: "passthrough (poses as received) or mesh_icp"}
  tracking_prior: {default: first, doc: "with mesh_icp: first (seeded by the first pose) or refine (each received pose corrected against the mesh; depth registered to colour)"}
nodes:
  - type: dds_subscriber
    name: subscriber
    params: {domain_id: $(arg domain_id), durability: $(arg durability), reliability: $(arg reliability), depth: 30, frames: $(arg frames), calibration: $(arg calibration)}
    remap: {pose: received_pose}
  - type: pose_tracker
    name: tracker
    params: {mode: $(arg tracking), mesh: $(arg mesh), prior: $(arg tracking_prior)}
    remap: {prior: received_pose}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh), shutter_s: $(arg shutter_s)}
  - type: illumination_learner
    name: learner
    params: {feedback_every: 0, save: $(arg out)/models.bin}
  - type: emitter_fitter
    name: emitters
    params: {mesh: $(arg mesh)}
    remap: {lit: lit_snapshot}
  - type: virtual_scene_loader
    name: objects
    params: {file: $(arg objects)}
  - type: ar_renderer
    name: ar
    params: {mesh: $(arg mesh), spp: $(arg spp), start_seq: $(arg learn_frames), summary: $(arg out)/ar_summary.json}
    remap: {snapshot: lit_snapshot}
  - type: dds_publisher
    name: ar_publisher
    params: {domain_id: $(arg domain_id), reliability: $(arg reliability), publish_frames: false, publish_poses: false, publish_ar: true}
    remap: {ar: image}
  - type: image_writer
    name: ar_writer
    params: {pattern: "$(arg out)/ar/ar_{seq:04}.png"}
