// netrobots_ns3: per-packet traces of netrobots' channels from an ns-3 network (issue 19).
//
// Every channel is a periodic UDP stream: the sender sends one packet of `packet_size` bytes
// (UDP payload: the sequence number and the send time, padded) at offset + k * sample_period
// for 0 <= offset + k * sample_period <= duration; the receiver notes when each arrives.
// `<out>/<channel>.csv` is the trace of netrobots' `kind = "trace"` link (crates/links/src/
// trace.rs): `sequence,send_time,arrival_time`, seconds of scenario time, arrival empty when the
// packet never arrived (dropped by a queue, lost on the air after the MAC's retries, or not yet
// arrived `drain` seconds after the last send).
//
// Topologies (--topology):
//   p2p   each channel its own point-to-point link (--rate, --delay) between two nodes, a DropTail
//         queue of --queue packets at the sender's device, optional Poisson cross traffic on
//         the same link (--cross-rate bit/s of --cross-size byte packets, sender -> receiver).
//   csma  one node per robot on a shared CSMA bus (--rate, --delay, DropTail --queue packets per
//         device); --stations N > robots adds N - robots nodes sending Poisson cross traffic.
//   wifi  an 802.11 cell: one station per robot (--stations N > robots adds stations sending
//         cross traffic), on a circle of --radius m (YANS channel, log-distance loss),
//         --wifi-mode adhoc (direct) or infra (an AP in the centre relays every frame),
//         --standard a|b|g|n, --wifi-rate (ConstantRateWifiManager data mode, "" = Minstrel-free
//         default of the standard: Ideal manager), the MAC queue --queue packets / --max-delay s.
//
// Time: ns-3 runs --warmup s before the scenario's t = 0 (association, beacons); traces are in
// scenario time. Arrival = ns-3 arrival - warmup + extra delay (the channel list's column plus
// --extra-delay): a fixed propagation delay added to every delivered packet, e.g. to keep
// latency >= the integrator's dt (the trace link refuses a packet younger than dt), or to add
// the scenario's own constant delay to the network's.
//
// Input (--channels FILE): CSV with a header line, one channel a line:
//   name,sender,receiver,sample_period,packet_size,offset,duration[,extra_delay]
//   name: the trace's file name (no '/', not starting with '.'); sender/receiver: node labels
//   (any text; equal labels are one node); seconds, bytes (>= 16), seconds, seconds, seconds.
//
// Deterministic given --seed: RngSeedManager::SetSeed(1), SetRun(seed), fixed stream numbers.
//
// Build (Debian's libns3-dev, ns-3.37; its pkg-config files are broken, so name the libraries):
//   g++ -std=c++17 -O2 -I/usr/include tools/ns3/netrobots_ns3.cc -o netrobots_ns3 \
//     -lns3-core -lns3-network -lns3-internet -lns3-point-to-point -lns3-csma -lns3-wifi \
//     -lns3-mobility -lns3-propagation -lns3-traffic-control -lns3-spectrum -lns3-antenna
// (python/netrobots/network_ns3.py builds it on demand.)

#include "ns3/core-module.h"
#include "ns3/csma-module.h"
#include "ns3/internet-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/point-to-point-module.h"
#include "ns3/traffic-control-module.h"
#include "ns3/wifi-module.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace ns3;

namespace
{

struct Channel
{
    std::string name;
    std::string sender;
    std::string receiver;
    double period = 0.0;
    uint32_t size = 0;
    double offset = 0.0;
    double duration = 0.0;
    double extraDelay = 0.0;
    // built
    Ptr<Socket> tx;
    Ptr<Socket> rx;
    uint64_t count = 0;              // packets to send
    std::vector<int64_t> arrivalNs;  // -1 = not arrived
};

std::vector<Channel> g_channels;
double g_warmup = 0.0;

[[noreturn]] void
Fail(const std::string& msg)
{
    std::cerr << "netrobots_ns3: error: " << msg << std::endl;
    std::exit(2);
}

std::vector<std::string>
SplitCsv(const std::string& line)
{
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string field;
    while (std::getline(ss, field, ','))
    {
        size_t a = field.find_first_not_of(" \t\r");
        size_t b = field.find_last_not_of(" \t\r");
        out.push_back(a == std::string::npos ? "" : field.substr(a, b - a + 1));
    }
    if (!line.empty() && line.back() == ',')
    {
        out.emplace_back();
    }
    return out;
}

double
Number(const std::string& text, const std::string& where)
{
    char* end = nullptr;
    double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(v))
    {
        Fail(where + ": '" + text + "' is not a finite number");
    }
    return v;
}

void
ReadChannels(const std::string& path)
{
    std::ifstream in(path);
    if (!in)
    {
        Fail("cannot read the channel list '" + path + "'");
    }
    std::string line;
    int lineNo = 0;
    bool header = true;
    while (std::getline(in, line))
    {
        ++lineNo;
        if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#')
        {
            continue;
        }
        if (header)
        {
            header = false;
            continue;
        }
        std::string where = path + ":" + std::to_string(lineNo);
        auto f = SplitCsv(line);
        if (f.size() != 7 && f.size() != 8)
        {
            Fail(where + ": expected name,sender,receiver,sample_period,packet_size,offset,"
                         "duration[,extra_delay]");
        }
        Channel c;
        c.name = f[0];
        if (c.name.empty() || c.name[0] == '.' || c.name.find('/') != std::string::npos)
        {
            Fail(where + ": channel name '" + c.name + "' must be a plain file name");
        }
        c.sender = f[1];
        c.receiver = f[2];
        if (c.sender == c.receiver)
        {
            Fail(where + ": sender and receiver are the same node '" + c.sender + "'");
        }
        c.period = Number(f[3], where + " sample_period");
        double size = Number(f[4], where + " packet_size");
        c.offset = Number(f[5], where + " offset");
        c.duration = Number(f[6], where + " duration");
        c.extraDelay = f.size() == 8 && !f[7].empty() ? Number(f[7], where + " extra_delay") : 0.0;
        if (c.period <= 0.0)
        {
            Fail(where + ": sample_period must be > 0 s");
        }
        if (size < 16 || size > 65000 || size != std::floor(size))
        {
            Fail(where + ": packet_size must be an integer in [16, 65000] bytes (it carries "
                         "the sequence number and the send time)");
        }
        c.size = static_cast<uint32_t>(size);
        if (c.offset < 0.0 || c.duration < c.offset)
        {
            Fail(where + ": need 0 <= offset <= duration");
        }
        if (c.extraDelay < 0.0)
        {
            Fail(where + ": extra_delay must be >= 0 s");
        }
        for (const auto& other : g_channels)
        {
            if (other.name == c.name)
            {
                Fail(where + ": channel name '" + c.name + "' given twice");
            }
        }
        c.count = static_cast<uint64_t>(std::floor((c.duration - c.offset) / c.period + 1e-9)) + 1;
        c.arrivalNs.assign(c.count, -1);
        g_channels.push_back(c);
    }
    if (g_channels.empty())
    {
        Fail("the channel list '" + path + "' has no channel");
    }
}

double
SendTime(const Channel& c, uint64_t k)
{
    return c.offset + static_cast<double>(k) * c.period;
}

void
SendPacket(uint32_t ch, uint64_t k)
{
    Channel& c = g_channels[ch];
    std::vector<uint8_t> buf(c.size, 0);
    double send = SendTime(c, k);
    std::memcpy(buf.data(), &k, sizeof k);
    std::memcpy(buf.data() + 8, &send, sizeof send);
    c.tx->Send(Create<Packet>(buf.data(), c.size));
    if (k + 1 < c.count)
    {
        Simulator::Schedule(Seconds(g_warmup + SendTime(c, k + 1)) - Simulator::Now(),
                            &SendPacket,
                            ch,
                            k + 1);
    }
}

void
Receive(uint32_t ch, Ptr<Socket> socket)
{
    Channel& c = g_channels[ch];
    while (Ptr<Packet> p = socket->Recv())
    {
        if (p->GetSize() < 16)
        {
            continue;
        }
        uint8_t head[8];
        p->CopyData(head, 8);
        uint64_t k;
        std::memcpy(&k, head, 8);
        if (k < c.count && c.arrivalNs[k] < 0)
        {
            c.arrivalNs[k] = Simulator::Now().GetNanoSeconds();
        }
    }
}

// Poisson cross traffic: `size`-byte UDP packets at `rate` bit/s from `socket` until `stop`.
struct Cross
{
    Ptr<Socket> socket;
    Ptr<ExponentialRandomVariable> gap;
    uint32_t size;
    Time stop;
};

std::vector<Cross> g_cross;

void
SendCross(uint32_t i)
{
    Cross& x = g_cross[i];
    x.socket->Send(Create<Packet>(x.size));
    Time next = Seconds(x.gap->GetValue());
    if (Simulator::Now() + next < x.stop)
    {
        Simulator::Schedule(next, &SendCross, i);
    }
}

void
Drain(Ptr<Socket> socket)
{
    while (socket->Recv())
    {
    }
}

const uint16_t kPortBase = 10000;
const uint16_t kCrossPort = 9;

void
Connect(uint32_t ch, Ptr<Node> from, Ptr<Node> to, Ipv4Address toAddr)
{
    Channel& c = g_channels[ch];
    uint16_t port = static_cast<uint16_t>(kPortBase + ch);
    c.rx = Socket::CreateSocket(to, UdpSocketFactory::GetTypeId());
    c.rx->Bind(InetSocketAddress(Ipv4Address::GetAny(), port));
    c.rx->SetRecvCallback(MakeBoundCallback(&Receive, ch));
    c.tx = Socket::CreateSocket(from, UdpSocketFactory::GetTypeId());
    c.tx->Connect(InetSocketAddress(toAddr, port));
}

void
CrossSink(Ptr<Node> node)
{
    Ptr<Socket> s = Socket::CreateSocket(node, UdpSocketFactory::GetTypeId());
    s->Bind(InetSocketAddress(Ipv4Address::GetAny(), kCrossPort));
    s->SetRecvCallback(MakeCallback(&Drain));
}

void
AddCross(Ptr<Node> from, Ipv4Address to, double rateBps, uint32_t size, double stop)
{
    Cross x;
    x.socket = Socket::CreateSocket(from, UdpSocketFactory::GetTypeId());
    x.socket->Connect(InetSocketAddress(to, kCrossPort));
    x.gap = CreateObject<ExponentialRandomVariable>();
    x.gap->SetAttribute("Mean", DoubleValue(size * 8.0 / rateBps));
    x.gap->SetStream(1000 + static_cast<int64_t>(g_cross.size()));
    x.size = size;
    x.stop = Seconds(g_warmup + stop);
    g_cross.push_back(x);
    uint32_t i = static_cast<uint32_t>(g_cross.size() - 1);
    Simulator::Schedule(Seconds(g_warmup) + Seconds(x.gap->GetValue()), &SendCross, i);
}

// Removes the queue disc Ipv4AddressHelper::Assign installs, so the device's DropTail queue is
// the only queue (a full queue drops the packet: DropTail).
void
BareDevices(const NetDeviceContainer& devs)
{
    for (uint32_t i = 0; i < devs.GetN(); ++i)
    {
        Ptr<NetDevice> d = devs.Get(i);
        Ptr<TrafficControlLayer> tc = d->GetNode()->GetObject<TrafficControlLayer>();
        if (tc && tc->GetRootQueueDiscOnDevice(d))
        {
            tc->DeleteRootQueueDiscOnDevice(d);
        }
    }
}

std::string
Fixed(double v, int decimals)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    std::string s(buf);
    if (s.find('.') != std::string::npos)
    {
        while (s.back() == '0')
        {
            s.pop_back();
        }
        if (s.back() == '.')
        {
            s.pop_back();
        }
    }
    return s;
}

} // namespace

int
main(int argc, char* argv[])
{
    std::string channels;
    std::string topology = "p2p";
    std::string out = ".";
    uint64_t seed = 1;
    double warmup = -1.0;
    double drain = 1.0;
    double extraDelay = 0.0;
    int decimals = 9;
    std::string rate;
    std::string delay;
    uint32_t queue = 0;
    double crossRate = 0.0;
    uint32_t crossSize = 1000;
    uint32_t stations = 0;
    std::string standard = "a";
    std::string wifiRate;
    std::string wifiMode = "adhoc";
    double radius = 10.0;
    double maxDelay = 0.5;

    CommandLine cmd(__FILE__);
    cmd.Usage("Per-packet traces of netrobots channels (see the comment at the top of the source).");
    cmd.AddValue("channels", "channel list CSV (name,sender,receiver,sample_period,packet_size,"
                             "offset,duration[,extra_delay])", channels);
    cmd.AddValue("topology", "p2p | csma | wifi", topology);
    cmd.AddValue("out", "output directory (must exist)", out);
    cmd.AddValue("seed", "run number of ns-3's RngSeedManager (SetSeed(1), SetRun(seed))", seed);
    cmd.AddValue("warmup", "s simulated before the scenario's t = 0 (default 0.1, infra 1)", warmup);
    cmd.AddValue("drain", "s simulated after the last send (later arrivals count lost)", drain);
    cmd.AddValue("extra-delay", "s added to every arrival (fixed propagation delay)", extraDelay);
    cmd.AddValue("decimals", "decimals of the times written (9 = ns, the simulator's resolution)",
                 decimals);
    cmd.AddValue("rate", "p2p/csma data rate (default 1Mbps p2p, 100Mbps csma)", rate);
    cmd.AddValue("delay", "p2p/csma propagation delay (default 50ms p2p, 6560ns csma)", delay);
    cmd.AddValue("queue", "DropTail / Wi-Fi MAC queue, packets (default 100, wifi 500)", queue);
    cmd.AddValue("cross-rate", "Poisson cross traffic, bit/s per source (0 = none)", crossRate);
    cmd.AddValue("cross-size", "cross-traffic packet size, bytes (UDP payload)", crossSize);
    cmd.AddValue("stations", "csma/wifi: nodes in all (>= robots; extras send cross traffic)",
                 stations);
    cmd.AddValue("standard", "wifi: a | b | g | n (2.4 GHz for b, g; 5 GHz for a, n)", standard);
    cmd.AddValue("wifi-rate", "wifi: ConstantRateWifiManager DataMode, e.g. OfdmRate24Mbps, "
                              "DsssRate11Mbps, HtMcs3 (empty: IdealWifiManager)", wifiRate);
    cmd.AddValue("wifi-mode", "wifi: adhoc | infra (an AP relays every frame)", wifiMode);
    cmd.AddValue("radius", "wifi: m, stations on a circle of this radius (AP at the centre)",
                 radius);
    cmd.AddValue("max-delay", "wifi: s a frame may wait in the MAC queue before it is dropped",
                 maxDelay);
    cmd.Parse(argc, argv);

    if (channels.empty())
    {
        Fail("--channels FILE is required");
    }
    if (topology != "p2p" && topology != "csma" && topology != "wifi")
    {
        Fail("--topology '" + topology + "': expected p2p, csma or wifi");
    }
    if (decimals < 3 || decimals > 12)
    {
        Fail("--decimals must be in [3, 12]");
    }
    if (extraDelay < 0.0 || drain < 0.0 || crossRate < 0.0 || radius <= 0.0 || maxDelay <= 0.0)
    {
        Fail("--extra-delay, --drain, --cross-rate must be >= 0; --radius, --max-delay > 0");
    }
    if (crossRate > 0.0 && crossSize < 1)
    {
        Fail("--cross-size must be >= 1 byte");
    }
    if (wifiMode != "adhoc" && wifiMode != "infra")
    {
        Fail("--wifi-mode '" + wifiMode + "': expected adhoc or infra");
    }
    ReadChannels(channels);
    g_warmup = warmup >= 0.0 ? warmup : (topology == "wifi" && wifiMode == "infra" ? 1.0 : 0.1);

    RngSeedManager::SetSeed(1);
    RngSeedManager::SetRun(seed);

    double end = 0.0;
    for (const auto& c : g_channels)
    {
        end = std::max(end, c.duration);
    }

    // Robot nodes: one per label, in order of first appearance.
    std::map<std::string, uint32_t> index;
    std::vector<std::string> labels;
    for (const auto& c : g_channels)
    {
        for (const auto& l : {c.sender, c.receiver})
        {
            if (index.emplace(l, labels.size()).second)
            {
                labels.push_back(l);
            }
        }
    }
    uint32_t robots = static_cast<uint32_t>(labels.size());
    if (topology != "p2p" && stations != 0 && stations < robots)
    {
        Fail("--stations " + std::to_string(stations) + " is fewer than the " +
             std::to_string(robots) + " nodes the channels name");
    }
    uint32_t nodesN = topology == "p2p" ? 0 : std::max(stations, robots);

    InternetStackHelper internet;
    Ipv4AddressHelper address;

    if (topology == "p2p")
    {
        PointToPointHelper p2p;
        p2p.SetDeviceAttribute("DataRate", StringValue(rate.empty() ? "1Mbps" : rate));
        p2p.SetChannelAttribute("Delay", StringValue(delay.empty() ? "50ms" : delay));
        p2p.SetQueue("ns3::DropTailQueue<Packet>",
                     "MaxSize",
                     QueueSizeValue(QueueSize(std::to_string(queue ? queue : 100) + "p")));
        for (uint32_t ch = 0; ch < g_channels.size(); ++ch)
        {
            NodeContainer pair;
            pair.Create(2);
            internet.Install(pair);
            NetDeviceContainer devs = p2p.Install(pair);
            std::string net = "10." + std::to_string(1 + ch / 250) + "." +
                              std::to_string(ch % 250) + ".0";
            address.SetBase(net.c_str(), "255.255.255.252");
            Ipv4InterfaceContainer ifs = address.Assign(devs);
            BareDevices(devs);
            Connect(ch, pair.Get(0), pair.Get(1), ifs.GetAddress(1));
            if (crossRate > 0.0)
            {
                CrossSink(pair.Get(1));
                AddCross(pair.Get(0), ifs.GetAddress(1), crossRate, crossSize, end);
            }
        }
    }
    else
    {
        NodeContainer nodes;
        nodes.Create(nodesN);
        NodeContainer ap;
        NetDeviceContainer devs;
        if (topology == "csma")
        {
            internet.Install(nodes);
            CsmaHelper csma;
            csma.SetChannelAttribute("DataRate", StringValue(rate.empty() ? "100Mbps" : rate));
            csma.SetChannelAttribute("Delay", StringValue(delay.empty() ? "6560ns" : delay));
            csma.SetQueue("ns3::DropTailQueue<Packet>",
                          "MaxSize",
                          QueueSizeValue(QueueSize(std::to_string(queue ? queue : 100) + "p")));
            devs = csma.Install(nodes);
        }
        else
        {
            Config::SetDefault("ns3::WifiMacQueue::MaxSize",
                               QueueSizeValue(QueueSize(std::to_string(queue ? queue : 500) + "p")));
            Config::SetDefault("ns3::WifiMacQueue::MaxDelay", TimeValue(Seconds(maxDelay)));
            WifiHelper wifi;
            WifiStandard std80211 = WIFI_STANDARD_80211a;
            std::string control = "OfdmRate6Mbps";
            if (standard == "a")
            {
                std80211 = WIFI_STANDARD_80211a;
            }
            else if (standard == "b")
            {
                std80211 = WIFI_STANDARD_80211b;
                control = "DsssRate1Mbps";
            }
            else if (standard == "g")
            {
                std80211 = WIFI_STANDARD_80211g;
                control = "ErpOfdmRate6Mbps";
            }
            else if (standard == "n")
            {
                std80211 = WIFI_STANDARD_80211n;
                control = "HtMcs0";
            }
            else
            {
                Fail("--standard '" + standard + "': expected a, b, g or n");
            }
            wifi.SetStandard(std80211);
            if (wifiRate.empty())
            {
                wifi.SetRemoteStationManager("ns3::IdealWifiManager");
            }
            else
            {
                wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager",
                                             "DataMode",
                                             StringValue(wifiRate),
                                             "ControlMode",
                                             StringValue(control));
            }
            YansWifiChannelHelper channel = YansWifiChannelHelper::Default();
            YansWifiPhyHelper phy;
            phy.SetChannel(channel.Create());
            WifiMacHelper mac;
            Ssid ssid("netrobots");
            MobilityHelper mobility;
            Ptr<ListPositionAllocator> pos = CreateObject<ListPositionAllocator>();
            for (uint32_t i = 0; i < nodesN; ++i)
            {
                double a = 2.0 * M_PI * i / nodesN;
                pos->Add(Vector(radius * std::cos(a), radius * std::sin(a), 0.0));
            }
            mobility.SetPositionAllocator(pos);
            mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
            mobility.Install(nodes);
            if (wifiMode == "adhoc")
            {
                mac.SetType("ns3::AdhocWifiMac");
                devs = wifi.Install(phy, mac, nodes);
            }
            else
            {
                mac.SetType("ns3::StaWifiMac", "Ssid", SsidValue(ssid));
                devs = wifi.Install(phy, mac, nodes);
                ap.Create(1);
                Ptr<ListPositionAllocator> centre = CreateObject<ListPositionAllocator>();
                centre->Add(Vector(0.0, 0.0, 0.0));
                mobility.SetPositionAllocator(centre);
                mobility.Install(ap);
                mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(ssid));
                NetDeviceContainer apDev = wifi.Install(phy, mac, ap);
                devs.Add(apDev);
            }
            wifi.AssignStreams(devs, 0);
            internet.Install(nodes);
            if (wifiMode == "infra")
            {
                internet.Install(ap);
            }
        }
        address.SetBase("10.1.0.0", "255.255.0.0");
        Ipv4InterfaceContainer ifs = address.Assign(devs);
        BareDevices(devs);
        NeighborCacheHelper neighbors;  // static ARP: no resolution delay on the first packets
        neighbors.PopulateNeighborCache();
        for (uint32_t ch = 0; ch < g_channels.size(); ++ch)
        {
            uint32_t s = index[g_channels[ch].sender];
            uint32_t r = index[g_channels[ch].receiver];
            Connect(ch, nodes.Get(s), nodes.Get(r), ifs.GetAddress(r));
        }
        if (crossRate > 0.0 && nodesN > robots)
        {
            // extra stations send to the AP (infra) or to the first robot node
            bool toAp = topology == "wifi" && wifiMode == "infra";
            Ptr<Node> sink = toAp ? ap.Get(0) : nodes.Get(0);
            Ipv4Address sinkAddr = ifs.GetAddress(toAp ? nodesN : 0);
            CrossSink(sink);
            for (uint32_t i = robots; i < nodesN; ++i)
            {
                AddCross(nodes.Get(i), sinkAddr, crossRate, crossSize, end);
            }
        }
    }

    for (uint32_t ch = 0; ch < g_channels.size(); ++ch)
    {
        Simulator::Schedule(Seconds(g_warmup + SendTime(g_channels[ch], 0)), &SendPacket, ch, 0);
    }
    Simulator::Stop(Seconds(g_warmup + end + drain));
    Simulator::Run();

    if (topology == "wifi")
    {
        // after Run: the PHY's operating channel is set when the simulation starts
        Ptr<Node> node = g_channels[0].tx->GetNode();
        Ptr<WifiNetDevice> dev;
        for (uint32_t i = 0; i < node->GetNDevices() && !dev; ++i)
        {
            dev = DynamicCast<WifiNetDevice>(node->GetDevice(i));
        }
        if (dev)
        {
            Ptr<WifiPhy> phy = dev->GetPhy();
            std::cout << "# wifi: 802.11" << standard << ", channel "
                      << unsigned(phy->GetChannelNumber()) << ", " << phy->GetFrequency() << " MHz, "
                      << phy->GetChannelWidth() << " MHz wide, " << wifiMode << ", "
                      << (wifiRate.empty() ? "IdealWifiManager" : wifiRate) << "\n";
        }
    }

    std::cout << "channel,sent,delivered,lost,mean_latency_s,max_latency_s\n";
    for (const auto& c : g_channels)
    {
        std::string path = out + "/" + c.name + ".csv";
        std::FILE* f = std::fopen(path.c_str(), "w");
        if (!f)
        {
            Fail("cannot write '" + path + "'");
        }
        std::fprintf(f, "sequence,send_time,arrival_time\n");
        uint64_t delivered = 0;
        double sum = 0.0;
        double worst = 0.0;
        for (uint64_t k = 0; k < c.count; ++k)
        {
            double send = SendTime(c, k);
            std::string arrival;
            if (c.arrivalNs[k] >= 0)
            {
                double a = static_cast<double>(c.arrivalNs[k]) * 1e-9 - g_warmup + c.extraDelay +
                           extraDelay;
                // rounded up to the written decimals: never earlier than simulated
                double scale = std::pow(10.0, decimals);
                a = std::ceil(a * scale - 1e-6) / scale;
                arrival = Fixed(a, decimals);
                ++delivered;
                sum += a - send;
                worst = std::max(worst, a - send);
            }
            std::fprintf(f, "%llu,%s,%s\n", static_cast<unsigned long long>(k),
                         Fixed(send, decimals).c_str(), arrival.c_str());
        }
        if (std::fclose(f) != 0)
        {
            Fail("cannot write '" + path + "'");
        }
        std::cout << c.name << "," << c.count << "," << delivered << "," << c.count - delivered
                  << "," << (delivered ? sum / delivered : 0.0) << "," << worst << "\n";
    }
    Simulator::Destroy();
    return 0;
}
