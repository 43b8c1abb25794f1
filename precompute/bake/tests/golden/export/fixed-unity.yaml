%YAML 1.1
%TAG !u! tag:unity3d.com,2011:
--- !u!205 &2050000001
# facetlod export of fixed: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.05
# target camera: vertical FOV 70.0°, viewport height 1440.0 px, bounding radius 1.5
# Unity's LODGroup has no hysteresis that keeps exactly one LOD drawn: each LOD switches at threshold 0.25 both ways (the margin is not used)
# Paste into the prefab of the object (its LOD renderers assigned in the editor). m_Size is
# the bounding diameter in the group's local units; QualitySettings.lodBias 1.
LODGroup:
  m_ObjectHideFlags: 0
  m_CorrespondingSourceObject: {fileID: 0}
  m_PrefabInstance: {fileID: 0}
  m_PrefabAsset: {fileID: 0}
  m_GameObject: {fileID: 0}
  serializedVersion: 2
  m_LocalReferencePoint: {x: 0.0, y: 0.25, z: 0.0}
  m_Size: 3.0
  m_FadeMode: 0
  m_AnimateCrossFading: 0
  m_LastLODIsBillboard: 0
  m_LODs:
  - screenRelativeHeight: 0.17401801
    fadeTransitionWidth: 0
    renderers: []  # fixed LOD 0 (256 triangles)
  - screenRelativeHeight: 0.09555658
    fadeTransitionWidth: 0
    renderers: []  # fixed LOD 1 (96 triangles)
  - screenRelativeHeight: 0.056799583
    fadeTransitionWidth: 0
    renderers: []  # fixed LOD 2 (48 triangles)
  - screenRelativeHeight: 0.0
    fadeTransitionWidth: 0
    renderers: []  # fixed LOD 3 (32 triangles)
  m_Enabled: 1
