<?xml version="1.0" encoding="UTF-8" ?>
<!-- Participant announcements every 0.5 s instead of FastDDS's 3 s (lease unchanged, 20 s).
     Why: a participant that already exists discovers one that joins later only at its own next
     periodic announcement in about half the cases (localhost discovery, Jazzy wheels), so a
     short episode could end before a long-lived recorder or planner saw the nodes that served
     it. The join times with and without this profile: docs/performance.md, "ROS transport".
     Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (hrc_graph.Graph processes and SpinningNode
     hosts set it unless it is already set); rmw_fastrtps honours these discovery settings with
     localhost discovery (transports it overrides). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="hrc_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
