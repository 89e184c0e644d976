<?xml version="1.0" encoding="UTF-8" ?>
<!-- Participant announcements every 0.5 s instead of FastDDS's 3 s (lease unchanged, 20 s).
     Why: a participant that already exists discovers one that joins later only at its own next
     periodic announcement in about half the cases measured here (localhost discovery, Jazzy
     wheels): 0.2 s or 1.7-2.9 s, so a short episode could end before a long-lived recorder or
     planner saw the nodes that served it. With 0.5 s: at most 0.8 s (10 of 10 joins).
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
