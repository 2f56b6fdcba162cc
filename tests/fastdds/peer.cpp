// A foreign ROS 2 peer for axode_node on eProsima Fast DDS 2.9 (the DDS of ROS 2's
// default RMW, rmw_fastrtps_cpp), without a ROS installation: it publishes
// sensor_msgs/JointState as an rclcpp node does (topic rt/joint_states, ROS 2's DDS type
// names, reliable/volatile/keep-last-10) and records what the node publishes on
// rt<node>/axes (axode_msgs/ScrewAxisArray) and rt<node>/twist/<a>/<b>
// (geometry_msgs/TwistStamped). The types come from tests/fastdds/idl/ through fastddsgen
// (tests/ros_fastdds.rs builds this file). Loopback only: one UDPv4 transport
// whitelisted to 127.0.0.1, no builtin transports (no shared memory, no other
// interface), no multicast, discovery by unicast to 127.0.0.1.
//
//   axode_fastdds_peer --domain D [--node /axode] [--twist a/b]... [--timeout S]
//                      --state SEC NSEC NAMES POSITIONS VELOCITIES ...
// NAMES, POSITIONS, VELOCITIES: comma-separated lists (VELOCITIES `-` for none). Each
// state is published (again every 0.5 s) until the node answers it on every topic, then
// the next one. Prints a JSON report on stdout; exits 1, saying on stderr what it did
// not receive, when something is missing by the deadline (--timeout, default 60 s).

#include "axode_msgsPubSubTypes.h"
#include "geometry_msgsPubSubTypes.h"
#include "sensor_msgsPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;
using Clock = std::chrono::steady_clock;

namespace {

struct State {
    int32_t sec = 0;
    uint32_t nanosec = 0;
    std::vector<std::string> name;
    std::vector<double> position;
    std::vector<double> velocity;
    int published = 0;
    double first_publish_s = -1.0;
    double answered_s = -1.0;
};

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    if (s.empty() || s == "-") {
        return out;
    }
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) {
        out.push_back(item);
    }
    return out;
}

std::vector<double> numbers(const std::string& s) {
    std::vector<double> out;
    for (const auto& x : split(s)) {
        out.push_back(std::strtod(x.c_str(), nullptr));
    }
    return out;
}

// JSON text of a double (NaN and infinities as strings: JSON has no such numbers).
std::string num(double x) {
    if (std::isnan(x)) {
        return "\"NaN\"";
    }
    if (std::isinf(x)) {
        return x > 0 ? "\"inf\"" : "\"-inf\"";
    }
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

std::string str(const std::string& s) {
    std::string out = "\"";
    for (unsigned char c : s) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += static_cast<char>(c);
        } else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
        } else {
            out += static_cast<char>(c);
        }
    }
    return out + "\"";
}

template <class V>
std::string xyz(const V& v) {
    return "{\"x\":" + num(v.x()) + ",\"y\":" + num(v.y()) + ",\"z\":" + num(v.z()) + "}";
}

std::string header(const std_msgs::msg::dds_::Header_& h) {
    return "{\"stamp\":{\"sec\":" + std::to_string(h.stamp().sec()) +
           ",\"nanosec\":" + std::to_string(h.stamp().nanosec()) +
           "},\"frame_id\":" + str(h.frame_id()) + "}";
}

std::string twist(const geometry_msgs::msg::dds_::Twist_& t) {
    return "{\"linear\":" + xyz(t.linear()) + ",\"angular\":" + xyz(t.angular()) + "}";
}

std::string to_json(const axode_msgs::msg::dds_::ScrewAxisArray_& m) {
    std::string s = "{\"header\":" + header(m.header()) + ",\"mechanism\":" + str(m.mechanism()) +
                    ",\"mobility\":" + std::to_string(m.mobility()) +
                    ",\"unit_rate\":" + (m.unit_rate() ? "true" : "false") +
                    ",\"residual\":" + num(m.residual()) + ",\"projection\":" + num(m.projection()) +
                    ",\"free_directions\":" + std::to_string(m.free_directions()) + ",\"axes\":[";
    bool first = true;
    for (const auto& a : m.axes()) {
        s += first ? "" : ",";
        first = false;
        s += "{\"a\":" + str(a.a()) + ",\"b\":" + str(a.b()) +
             ",\"motion\":" + std::to_string(a.motion()) +
             ",\"axis_class\":" + std::to_string(a.axis_class()) +
             ",\"has_axis\":" + (a.has_axis() ? "true" : "false") +
             ",\"direction\":" + xyz(a.direction()) + ",\"point\":" + xyz(a.point()) +
             ",\"pitch\":" + num(a.pitch()) + ",\"rate\":" + num(a.rate()) +
             ",\"twist\":" + twist(a.twist()) + "}";
    }
    return s + "]}";
}

std::string to_json(const geometry_msgs::msg::dds_::TwistStamped_& m) {
    return "{\"header\":" + header(m.header()) + ",\"twist\":" + twist(m.twist()) + "}";
}

using Stamp = std::pair<int32_t, uint32_t>;

// One subscription: its reader, and every valid sample taken (in arrival order) as
// JSON with its stamp.
struct Recorder {
    std::string key;
    std::string topic;
    DataReader* reader = nullptr;
    bool axes = false;
    std::vector<std::pair<Stamp, std::string>> got;
    std::map<Stamp, int> count;
    int before_first_publish = 0;

    // Takes everything the reader holds; returns how many valid samples.
    int take(bool published_yet) {
        int n = 0;
        SampleInfo info;
        for (;;) {
            Stamp st;
            std::string js;
            if (axes) {
                axode_msgs::msg::dds_::ScrewAxisArray_ m;
                if (reader->take_next_sample(&m, &info) != ReturnCode_t::RETCODE_OK) {
                    break;
                }
                if (!info.valid_data) {
                    continue;
                }
                st = {m.header().stamp().sec(), m.header().stamp().nanosec()};
                js = to_json(m);
            } else {
                geometry_msgs::msg::dds_::TwistStamped_ m;
                if (reader->take_next_sample(&m, &info) != ReturnCode_t::RETCODE_OK) {
                    break;
                }
                if (!info.valid_data) {
                    continue;
                }
                st = {m.header().stamp().sec(), m.header().stamp().nanosec()};
                js = to_json(m);
            }
            ++n;
            if (!published_yet) {
                ++before_first_publish;
            }
            ++count[st];
            got.emplace_back(st, std::move(js));
        }
        return n;
    }
};

[[noreturn]] void usage(const char* why) {
    std::fprintf(stderr,
                 "axode_fastdds_peer: %s\nusage: axode_fastdds_peer --domain D [--node /axode] "
                 "[--twist a/b]... [--timeout S] --state SEC NSEC NAMES POSITIONS VELOCITIES ...\n",
                 why);
    std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
    int domain = -1;
    std::string node = "/axode";
    std::vector<std::string> twists;
    double timeout_s = 60.0;
    std::vector<State> states;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto need = [&](int k) {
            if (i + k >= argc) {
                usage(("missing values after " + a).c_str());
            }
        };
        if (a == "--domain") {
            need(1);
            domain = std::atoi(argv[++i]);
        } else if (a == "--node") {
            need(1);
            node = argv[++i];
        } else if (a == "--twist") {
            need(1);
            twists.push_back(argv[++i]);
        } else if (a == "--timeout") {
            need(1);
            timeout_s = std::strtod(argv[++i], nullptr);
        } else if (a == "--state") {
            need(5);
            State s;
            s.sec = static_cast<int32_t>(std::strtol(argv[i + 1], nullptr, 10));
            s.nanosec = static_cast<uint32_t>(std::strtoul(argv[i + 2], nullptr, 10));
            s.name = split(argv[i + 3]);
            s.position = numbers(argv[i + 4]);
            s.velocity = numbers(argv[i + 5]);
            states.push_back(s);
            i += 5;
        } else {
            usage(("unknown argument " + a).c_str());
        }
    }
    if (domain < 0 || domain > 232) {
        usage("--domain 0..232 is required");
    }
    if (states.empty()) {
        usage("at least one --state");
    }
    while (node.size() > 1 && node.back() == '/') {
        node.pop_back();
    }
    const auto t0 = Clock::now();
    const auto deadline = t0 + std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
    auto since = [&](Clock::time_point t) {
        return std::chrono::duration<double>(t - t0).count();
    };

    // Loopback only: UDPv4 on 127.0.0.1, no builtin transports (UDP on every interface
    // and shared memory), no multicast locators; discovery announcements to
    // 127.0.0.1 for participant ids 0..39 (as the Cyclone peer's config).
    DomainParticipantQos pqos;
    pqos.name("axode_fastdds_peer");
    pqos.transport().use_builtin_transports = false;
    auto udp = std::make_shared<UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.push_back("127.0.0.1");
    udp->maxInitialPeersRange = 40;
    pqos.transport().user_transports.push_back(udp);
    Locator_t lo;
    lo.kind = LOCATOR_KIND_UDPv4;
    IPLocator::setIPv4(lo, 127, 0, 0, 1);
    pqos.wire_protocol().builtin.initialPeersList.push_back(lo);
    // Unicast metatraffic and user traffic on 127.0.0.1 (port 0: the well-known port of
    // the participant id); given explicitly, they replace the multicast defaults.
    pqos.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(lo);
    pqos.wire_protocol().default_unicast_locator_list.push_back(lo);

    auto* factory = DomainParticipantFactory::get_instance();
    DomainParticipant* dp = factory->create_participant(static_cast<DomainId_t>(domain), pqos);
    if (dp == nullptr) {
        std::fprintf(stderr, "axode_fastdds_peer: cannot create the participant on domain %d\n",
                     domain);
        return 1;
    }

    TypeSupport js_type(new sensor_msgs::msg::dds_::JointState_PubSubType());
    TypeSupport axes_type(new axode_msgs::msg::dds_::ScrewAxisArray_PubSubType());
    TypeSupport twist_type(new geometry_msgs::msg::dds_::TwistStamped_PubSubType());
    js_type.register_type(dp);
    axes_type.register_type(dp);
    twist_type.register_type(dp);

    // rclcpp's default publisher: reliable, volatile, keep last 10.
    DataWriterQos wqos = DATAWRITER_QOS_DEFAULT;
    wqos.reliability().kind = RELIABLE_RELIABILITY_QOS;
    wqos.durability().kind = VOLATILE_DURABILITY_QOS;
    wqos.history().kind = KEEP_LAST_HISTORY_QOS;
    wqos.history().depth = 10;
    wqos.data_sharing().off();
    // Readers of the node's outputs (reliable, volatile): deep enough to keep every
    // answer between two polls.
    DataReaderQos rqos = DATAREADER_QOS_DEFAULT;
    rqos.reliability().kind = RELIABLE_RELIABILITY_QOS;
    rqos.durability().kind = VOLATILE_DURABILITY_QOS;
    rqos.history().kind = KEEP_LAST_HISTORY_QOS;
    rqos.history().depth = 1000;
    rqos.data_sharing().off();

    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Topic* js_topic = dp->create_topic("rt/joint_states", js_type.get_type_name(), TOPIC_QOS_DEFAULT);
    DataWriter* writer = pub->create_datawriter(js_topic, wqos);
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    std::vector<Recorder> recs;
    auto add = [&](const std::string& key, const std::string& topic, bool axes) {
        recs.emplace_back();
        recs.back().key = key;
        recs.back().topic = topic;
        recs.back().axes = axes;
    };
    add("axes", "rt" + node + "/axes", true);
    for (const auto& t : twists) {
        add("twist:" + t, "rt" + node + "/twist/" + t, false);
    }
    for (auto& r : recs) {
        Topic* topic = dp->create_topic(
            r.topic, r.axes ? axes_type.get_type_name() : twist_type.get_type_name(), TOPIC_QOS_DEFAULT);
        r.reader = topic ? sub->create_datareader(topic, rqos) : nullptr;
    }
    if (writer == nullptr) {
        std::fprintf(stderr, "axode_fastdds_peer: cannot create the joint_states writer\n");
        return 1;
    }
    for (auto& r : recs) {
        if (r.reader == nullptr) {
            std::fprintf(stderr, "axode_fastdds_peer: cannot create the reader of %s\n", r.topic.c_str());
            return 1;
        }
    }

    std::vector<std::string> errors;
    bool published_yet = false;
    auto poll = [&]() {
        for (auto& r : recs) {
            r.take(published_yet);
        }
    };
    // Discovery: the node's joint_states reader, and a writer on every output topic.
    double matched_s = -1.0;
    while (Clock::now() < deadline) {
        PublicationMatchedStatus ps;
        writer->get_publication_matched_status(ps);
        bool all = ps.current_count > 0;
        for (auto& r : recs) {
            SubscriptionMatchedStatus ss;
            r.reader->get_subscription_matched_status(ss);
            all = all && ss.current_count > 0;
        }
        poll();
        if (all) {
            matched_s = since(Clock::now());
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (matched_s < 0) {
        PublicationMatchedStatus ps;
        writer->get_publication_matched_status(ps);
        if (ps.current_count == 0) {
            errors.push_back("no reader of rt/joint_states (the node's subscription) discovered within " +
                             num(timeout_s) + " s");
        }
        for (auto& r : recs) {
            SubscriptionMatchedStatus ss;
            r.reader->get_subscription_matched_status(ss);
            if (ss.current_count == 0) {
                errors.push_back("no writer of " + r.topic + " discovered within " + num(timeout_s) + " s");
            }
        }
    }

    // The states, one at a time: published (again every 0.5 s, the node's reader being
    // best effort by default) until every topic has an answer with the state's stamp.
    size_t done = 0;
    for (auto& s : states) {
        if (!errors.empty()) {
            break;
        }
        const Stamp st{s.sec, s.nanosec};
        sensor_msgs::msg::dds_::JointState_ msg;
        msg.header().stamp().sec(s.sec);
        msg.header().stamp().nanosec(s.nanosec);
        msg.name(s.name);
        msg.position(s.position);
        msg.velocity(s.velocity);
        auto last = Clock::now() - std::chrono::seconds(1);
        bool answered = false;
        while (Clock::now() < deadline) {
            if (Clock::now() - last >= std::chrono::milliseconds(500)) {
                poll();
                published_yet = true;
                writer->write(&msg);
                last = Clock::now();
                if (s.published++ == 0) {
                    s.first_publish_s = since(last);
                }
            }
            recs.front().reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 5000000));
            poll();
            answered = true;
            for (auto& r : recs) {
                answered = answered && r.count.count(st) > 0;
            }
            if (answered) {
                s.answered_s = since(Clock::now());
                break;
            }
        }
        if (!answered) {
            std::string what = "no answer to the JointState stamped (sec " + std::to_string(s.sec) +
                               ", nanosec " + std::to_string(s.nanosec) + ") (published " +
                               std::to_string(s.published) + " times) on";
            for (auto& r : recs) {
                if (r.count.count(st) == 0) {
                    what += " " + r.topic;
                }
            }
            errors.push_back(what + " within " + num(timeout_s) + " s");
            break;
        }
        ++done;
    }
    // Late duplicates (answers to a state published twice): a short, bounded drain.
    const auto drain_end = std::min(deadline, Clock::now() + std::chrono::milliseconds(300));
    while (Clock::now() < drain_end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        poll();
    }

    std::string out = "{\"ok\":" + std::string(errors.empty() ? "true" : "false") + ",\"errors\":[";
    for (size_t i = 0; i < errors.size(); ++i) {
        out += (i ? "," : "") + str(errors[i]);
    }
    out += "],\"matched_s\":" + num(matched_s) + ",\"states_answered\":" + std::to_string(done) +
           ",\"states\":[";
    for (size_t i = 0; i < states.size(); ++i) {
        const auto& s = states[i];
        out += (i ? "," : "") + std::string("{\"stamp\":[") + std::to_string(s.sec) + "," +
               std::to_string(s.nanosec) + "],\"published\":" + std::to_string(s.published) +
               ",\"first_publish_s\":" + num(s.first_publish_s) +
               ",\"answered_s\":" + num(s.answered_s) + "}";
    }
    out += "],\"before_first_publish\":{";
    for (size_t i = 0; i < recs.size(); ++i) {
        out += (i ? "," : "") + str(recs[i].key) + ":" + std::to_string(recs[i].before_first_publish);
    }
    out += "},\"received\":{";
    for (size_t i = 0; i < recs.size(); ++i) {
        out += (i ? "," : "") + str(recs[i].key) + ":[";
        for (size_t k = 0; k < recs[i].got.size(); ++k) {
            out += (k ? "," : "") + recs[i].got[k].second;
        }
        out += "]";
    }
    out += "}}";
    std::printf("%s\n", out.c_str());
    std::fflush(stdout);
    for (const auto& e : errors) {
        std::fprintf(stderr, "axode_fastdds_peer: %s\n", e.c_str());
    }

    dp->delete_contained_entities();
    factory->delete_participant(dp);
    return errors.empty() ? 0 : 1;
}
